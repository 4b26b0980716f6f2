#include "moire_pcl/simulation/scene.h"

#include "moire_pcl/common/exceptions.h"

#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/obj_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace moire_pcl {

std::string Shape::faceName(int face) const { return face == 0 ? "surface" : "face" + std::to_string(face); }

// ---------------------------------------------------------------------------------------------
PlaneShape::PlaneShape(const Eigen::Vector4d& plane) {
  const double s = plane.head<3>().norm();
  if (!(s > 0)) throw SceneError("plane normal must be non-zero");
  n_ = plane.head<3>() / s;
  d_ = plane[3] / s;
}

PlaneShape::PlaneShape(const Eigen::Vector3d& centre, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                       double hu, double hv)
    : c_(centre), u_(u.normalized()), v_(v.normalized()), hu_(hu), hv_(hv) {
  n_ = u_.cross(v_).normalized();
  d_ = -n_.dot(c_);
}

bool PlaneShape::intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  const double den = n_.dot(ray.dir);
  if (std::abs(den) < 1e-15) return false;
  const double t = -(n_.dot(ray.origin) + d_) / den;
  if (!(t > t_min && t < t_max)) return false;
  const Eigen::Vector3d X = ray.origin + t * ray.dir;
  if (hu_ > 0) {
    const Eigen::Vector3d r = X - c_;
    if (std::abs(r.dot(u_)) > hu_ || std::abs(r.dot(v_)) > hv_) return false;
  }
  hit.t = t;
  hit.point = X;
  hit.normal = den < 0 ? n_ : Eigen::Vector3d(-n_);
  hit.face = 0;
  return true;
}

Eigen::Vector3d PlaneShape::closestPoint(const Eigen::Vector3d& X, int* face) const {
  if (face) *face = 0;
  Eigen::Vector3d P = X - (n_.dot(X) + d_) * n_;
  if (hu_ > 0) {
    const Eigen::Vector3d r = P - c_;
    P = c_ + std::clamp(r.dot(u_), -hu_, hu_) * u_ + std::clamp(r.dot(v_), -hv_, hv_) * v_;
  }
  return P;
}

// ---------------------------------------------------------------------------------------------
BoxShape::BoxShape(const Eigen::Vector3d& centre, const Eigen::Vector3d& size, const Eigen::Matrix3d& rotation)
    : c_(centre), half_(0.5 * size), R_(rotation) {
  if (!(size.minCoeff() > 0)) throw SceneError("box sizes must be positive");
}

std::string BoxShape::faceName(int face) const {
  static const char* names[6] = {"left (-x)", "right (+x)", "top (-y)", "bottom (+y)", "front (-z)", "back (+z)"};
  return face >= 0 && face < 6 ? names[face] : "?";
}

bool BoxShape::intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  // Slab test in the box frame.
  const Eigen::Vector3d o = R_.transpose() * (ray.origin - c_);
  const Eigen::Vector3d d = R_.transpose() * ray.dir;
  double t0 = t_min, t1 = t_max;
  int f0 = -1, f1 = -1;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (std::abs(o[a]) > half_[a]) return false;
      continue;
    }
    double ta = (-half_[a] - o[a]) / d[a], tb = (half_[a] - o[a]) / d[a];
    int fa = 2 * a, fb = 2 * a + 1;
    if (ta > tb) {
      std::swap(ta, tb);
      std::swap(fa, fb);
    }
    if (ta > t0) { t0 = ta; f0 = fa; }
    if (tb < t1) { t1 = tb; f1 = fb; }
    if (t0 > t1) return false;
  }
  double t;
  int f;
  if (f0 >= 0 && t0 > t_min) { t = t0; f = f0; }         // entering
  else if (f1 >= 0 && t1 < t_max) { t = t1; f = f1; }    // origin inside the box
  else return false;
  Eigen::Vector3d nl = Eigen::Vector3d::Zero();
  nl[f / 2] = (f % 2) ? 1.0 : -1.0;
  Eigen::Vector3d n = R_ * nl;
  if (n.dot(ray.dir) > 0) n = -n;
  hit.t = t;
  hit.point = ray.origin + t * ray.dir;
  hit.normal = n;
  hit.face = f;
  return true;
}

Eigen::Vector3d BoxShape::closestPoint(const Eigen::Vector3d& X, int* face) const {
  const Eigen::Vector3d o = R_.transpose() * (X - c_);
  Eigen::Vector3d q = o.cwiseMax(-half_).cwiseMin(half_);
  int f = 0;
  if (q == o) {  // inside: push out through the nearest face
    double best = 1e300;
    for (int a = 0; a < 3; ++a)
      for (int sgn = 0; sgn < 2; ++sgn) {
        const double dist = half_[a] - (sgn ? o[a] : -o[a]);
        if (dist < best) {
          best = dist;
          f = 2 * a + sgn;
        }
      }
    q = o;
    q[f / 2] = (f % 2) ? half_[f / 2] : -half_[f / 2];
  } else {  // outside: the face of the largest excess
    double best = -1;
    for (int a = 0; a < 3; ++a) {
      const double ex = std::abs(o[a]) - half_[a];
      if (ex > best) {
        best = ex;
        f = 2 * a + (o[a] > 0 ? 1 : 0);
      }
    }
  }
  if (face) *face = f;
  return c_ + R_ * q;
}

// ---------------------------------------------------------------------------------------------
CylinderShape::CylinderShape(const Eigen::Vector3d& base, const Eigen::Vector3d& axis, double radius, double length)
    : b_(base), a_(axis.normalized()), r_(radius), len_(length) {
  if (!(radius > 0) || !(length > 0)) throw SceneError("cylinder radius and length must be positive");
}

std::string CylinderShape::faceName(int face) const {
  return face == 0 ? "side" : face == 1 ? "base cap" : "top cap";
}

bool CylinderShape::intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  bool found = false;
  double best = t_max;
  const Eigen::Vector3d w = ray.origin - b_;
  const Eigen::Vector3d dp = ray.dir - ray.dir.dot(a_) * a_;
  const Eigen::Vector3d wp = w - w.dot(a_) * a_;
  const double A = dp.squaredNorm(), B = 2 * dp.dot(wp), C = wp.squaredNorm() - r_ * r_;
  if (A > 1e-18) {
    const double disc = B * B - 4 * A * C;
    if (disc >= 0) {
      const double sq = std::sqrt(disc);
      for (double t : {(-B - sq) / (2 * A), (-B + sq) / (2 * A)}) {
        if (!(t > t_min && t < best)) continue;
        const double h = (w + t * ray.dir).dot(a_);
        if (h < 0 || h > len_) continue;
        best = t;
        found = true;
        hit.t = t;
        hit.point = ray.origin + t * ray.dir;
        Eigen::Vector3d n = (hit.point - b_) - h * a_;
        n.normalize();
        hit.normal = n.dot(ray.dir) > 0 ? Eigen::Vector3d(-n) : n;
        hit.face = 0;
        break;
      }
    }
  }
  const double den = ray.dir.dot(a_);
  if (std::abs(den) > 1e-15) {
    for (int cap = 0; cap < 2; ++cap) {
      const double h = cap == 0 ? 0.0 : len_;
      const double t = (h - w.dot(a_)) / den;
      if (!(t > t_min && t < best)) continue;
      const Eigen::Vector3d X = ray.origin + t * ray.dir;
      const Eigen::Vector3d rr = (X - b_) - h * a_;
      if (rr.squaredNorm() > r_ * r_) continue;
      best = t;
      found = true;
      hit.t = t;
      hit.point = X;
      hit.normal = den > 0 ? Eigen::Vector3d(-a_) : a_;
      hit.face = 1 + cap;
    }
  }
  return found;
}

Eigen::Vector3d CylinderShape::closestPoint(const Eigen::Vector3d& X, int* face) const {
  const Eigen::Vector3d w = X - b_;
  const double h = w.dot(a_);
  Eigen::Vector3d radial = w - h * a_;
  const double r = radial.norm();
  const Eigen::Vector3d dir = r > 1e-12 ? Eigen::Vector3d(radial / r) : a_.unitOrthogonal();
  const bool inside = h >= 0 && h <= len_ && r <= r_;
  int f;
  Eigen::Vector3d P;
  if (inside) {
    const double ds = r_ - r, d0 = h, d1 = len_ - h;
    if (ds <= d0 && ds <= d1) { f = 0; P = b_ + h * a_ + r_ * dir; }
    else if (d0 <= d1) { f = 1; P = b_ + radial; }
    else { f = 2; P = b_ + len_ * a_ + radial; }
  } else {
    const double hc = std::clamp(h, 0.0, len_);
    const double rc = std::min(r, r_);
    P = b_ + hc * a_ + rc * dir;
    f = (h >= 0 && h <= len_) ? 0 : (h < 0 ? 1 : 2);
  }
  if (face) *face = f;
  return P;
}

// ---------------------------------------------------------------------------------------------
SphereShape::SphereShape(const Eigen::Vector3d& centre, double radius) : c_(centre), r_(radius) {
  if (!(radius > 0)) throw SceneError("sphere radius must be positive");
}

bool SphereShape::intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  const Eigen::Vector3d w = ray.origin - c_;
  const double A = ray.dir.squaredNorm(), B = 2 * ray.dir.dot(w), C = w.squaredNorm() - r_ * r_;
  const double disc = B * B - 4 * A * C;
  if (disc < 0) return false;
  const double sq = std::sqrt(disc);
  for (double t : {(-B - sq) / (2 * A), (-B + sq) / (2 * A)}) {
    if (!(t > t_min && t < t_max)) continue;
    hit.t = t;
    hit.point = ray.origin + t * ray.dir;
    Eigen::Vector3d n = (hit.point - c_) / r_;
    hit.normal = n.dot(ray.dir) > 0 ? Eigen::Vector3d(-n) : n;
    hit.face = 0;
    return true;
  }
  return false;
}

Eigen::Vector3d SphereShape::closestPoint(const Eigen::Vector3d& X, int* face) const {
  if (face) *face = 0;
  const Eigen::Vector3d w = X - c_;
  const double n = w.norm();
  return c_ + r_ * (n > 1e-12 ? Eigen::Vector3d(w / n) : Eigen::Vector3d::UnitZ());
}

// ---------------------------------------------------------------------------------------------
MeshShape::MeshShape(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles)
    : v_(std::move(vertices)), tris_(std::move(triangles)) {
  if (tris_.empty()) throw SceneError("mesh has no triangles");
  for (const auto& t : tris_)
    for (int k = 0; k < 3; ++k)
      if (t[k] < 0 || t[k] >= static_cast<int>(v_.size())) throw SceneError("mesh triangle index out of range");
  nodes_.reserve(2 * tris_.size());
  build(0, static_cast<int>(tris_.size()), 0);
}

int MeshShape::build(int first, int count, int depth) {
  Node node;
  node.lo = Eigen::Vector3d::Constant(1e300);
  node.hi = Eigen::Vector3d::Constant(-1e300);
  for (int i = first; i < first + count; ++i)
    for (int k = 0; k < 3; ++k) {
      node.lo = node.lo.cwiseMin(v_[tris_[i][k]]);
      node.hi = node.hi.cwiseMax(v_[tris_[i][k]]);
    }
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(node);
  if (count <= 4 || depth > 40) {
    nodes_[id].first = first;
    nodes_[id].count = count;
    return id;
  }
  // Median split on the longest axis of the centroids.
  int axis;
  (node.hi - node.lo).maxCoeff(&axis);
  auto centroid = [&](const Eigen::Vector3i& t) { return v_[t[0]][axis] + v_[t[1]][axis] + v_[t[2]][axis]; };
  const int mid = first + count / 2;
  std::nth_element(tris_.begin() + first, tris_.begin() + mid, tris_.begin() + first + count,
                   [&](const Eigen::Vector3i& a, const Eigen::Vector3i& b) { return centroid(a) < centroid(b); });
  const int l = build(first, mid - first, depth + 1);
  const int r = build(mid, first + count - mid, depth + 1);
  nodes_[id].left = l;
  nodes_[id].right = r;
  return id;
}

bool MeshShape::intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  const Eigen::Vector3d inv = ray.dir.cwiseInverse();
  double best = t_max;
  int best_tri = -1;
  int stack[128];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& n = nodes_[stack[--sp]];
    // Slab test of the node's box.
    double t0 = t_min, t1 = best;
    bool miss = false;
    for (int a = 0; a < 3 && !miss; ++a) {
      double ta = (n.lo[a] - ray.origin[a]) * inv[a], tb = (n.hi[a] - ray.origin[a]) * inv[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      miss = t0 > t1;
    }
    if (miss) continue;
    if (n.left < 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        // Moeller-Trumbore.
        const Eigen::Vector3d& p0 = v_[tris_[i][0]];
        const Eigen::Vector3d e1 = v_[tris_[i][1]] - p0, e2 = v_[tris_[i][2]] - p0;
        const Eigen::Vector3d pv = ray.dir.cross(e2);
        const double det = e1.dot(pv);
        if (std::abs(det) < 1e-18) continue;
        const double id = 1.0 / det;
        const Eigen::Vector3d tv = ray.origin - p0;
        const double u = tv.dot(pv) * id;
        if (u < 0 || u > 1) continue;
        const Eigen::Vector3d qv = tv.cross(e1);
        const double v = ray.dir.dot(qv) * id;
        if (v < 0 || u + v > 1) continue;
        const double t = e2.dot(qv) * id;
        if (t > t_min && t < best) {
          best = t;
          best_tri = i;
        }
      }
    } else if (sp + 2 <= 128) {
      stack[sp++] = n.left;
      stack[sp++] = n.right;
    }
  }
  if (best_tri < 0) return false;
  const Eigen::Vector3d& p0 = v_[tris_[best_tri][0]];
  Eigen::Vector3d nrm = (v_[tris_[best_tri][1]] - p0).cross(v_[tris_[best_tri][2]] - p0).normalized();
  hit.t = best;
  hit.point = ray.origin + best * ray.dir;
  hit.normal = nrm.dot(ray.dir) > 0 ? Eigen::Vector3d(-nrm) : nrm;
  hit.face = 0;
  return true;
}

namespace {
// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}
}  // namespace

Eigen::Vector3d MeshShape::closestPoint(const Eigen::Vector3d& X, int* face) const {
  if (face) *face = 0;
  double best = 1e300;
  Eigen::Vector3d bestP = v_[tris_[0][0]];
  int stack[128];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& n = nodes_[stack[--sp]];
    const Eigen::Vector3d q = X.cwiseMax(n.lo).cwiseMin(n.hi);
    if ((q - X).squaredNorm() >= best) continue;
    if (n.left < 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        const Eigen::Vector3d P = closestOnTriangle(X, v_[tris_[i][0]], v_[tris_[i][1]], v_[tris_[i][2]]);
        const double d = (P - X).squaredNorm();
        if (d < best) {
          best = d;
          bestP = P;
        }
      }
    } else if (sp + 2 <= 128) {
      stack[sp++] = n.left;
      stack[sp++] = n.right;
    }
  }
  return bestP;
}

std::shared_ptr<MeshShape> MeshShape::load(const std::string& path, double scale, const Eigen::Isometry3d& pose) {
  pcl::PolygonMesh mesh;
  const auto dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  int rc = -1;
  if (ext == "ply" || ext == "PLY") rc = pcl::io::loadPLYFile(path, mesh);
  else if (ext == "obj" || ext == "OBJ") rc = pcl::io::loadOBJFile(path, mesh);
  else throw SceneError("mesh '" + path + "': only .ply and .obj are supported");
  if (rc < 0) throw SceneError("cannot read mesh '" + path + "'");
  pcl::PointCloud<pcl::PointXYZ> pts;
  pcl::fromPCLPointCloud2(mesh.cloud, pts);
  std::vector<Eigen::Vector3d> v;
  v.reserve(pts.size());
  for (const auto& p : pts) v.push_back(pose * (scale * Eigen::Vector3d(p.x, p.y, p.z)));
  std::vector<Eigen::Vector3i> t;
  for (const auto& poly : mesh.polygons)  // fan-triangulate polygons
    for (size_t k = 2; k < poly.vertices.size(); ++k)
      t.emplace_back(static_cast<int>(poly.vertices[0]), static_cast<int>(poly.vertices[k - 1]),
                     static_cast<int>(poly.vertices[k]));
  if (t.empty()) throw SceneError("mesh '" + path + "' has no faces");
  return std::make_shared<MeshShape>(std::move(v), std::move(t));
}

// ---------------------------------------------------------------------------------------------
TransformedShape::TransformedShape(std::shared_ptr<const Shape> shape, const Eigen::Isometry3d& pose)
    : shape_(std::move(shape)), pose_(pose), inv_(pose.inverse()) {
  if (!shape_) throw SceneError("transformed shape without a shape");
}

bool TransformedShape::intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const {
  // Rigid motion keeps ray parameters: t along the mapped ray is t along the original one.
  const Ray local{inv_ * ray.origin, inv_.linear() * ray.dir};
  if (!shape_->intersect(local, t_min, t_max, hit)) return false;
  hit.point = pose_ * hit.point;
  hit.normal = pose_.linear() * hit.normal;
  return true;
}

Eigen::Vector3d TransformedShape::closestPoint(const Eigen::Vector3d& X, int* face) const {
  return pose_ * shape_->closestPoint(inv_ * X, face);
}

// ---------------------------------------------------------------------------------------------
double AlbedoTexture::value(const Eigen::Vector3d& P) const {
  if (kind == Kind::Uniform) return albedo;
  const Eigen::Vector3d X = local_frame ? Eigen::Vector3d((P - origin).dot(axis_u), (P - origin).dot(axis_v), 0.0) : P;
  switch (kind) {
    case Kind::Uniform: return albedo;
    case Kind::VerticalBands: {
      const double f = X.x() / period_mm - std::floor(X.x() / period_mm);
      return f < 0.5 ? albedo : albedo2;
    }
    case Kind::Checker: {
      const long a = static_cast<long>(std::floor(X.x() / (0.5 * period_mm)));
      const long b = static_cast<long>(std::floor(X.y() / (0.5 * period_mm)));
      return ((a + b) & 1) ? albedo2 : albedo;
    }
  }
  return albedo;
}

int Scene::add(const std::string& name, std::shared_ptr<const Shape> shape, const AlbedoTexture& albedo) {
  if (!shape) throw SceneError("object '" + name + "' has no shape");
  SceneObject o{name, std::move(shape), albedo, surface_count_};
  surface_count_ += o.shape->faceCount();
  objects_.push_back(std::move(o));
  return static_cast<int>(objects_.size()) - 1;
}

Scene Scene::transformed(const Eigen::Isometry3d& T) const {
  Scene out = *this;
  for (auto& o : out.objects_) o.shape = std::make_shared<TransformedShape>(o.shape, T);
  return out;
}

void Scene::setShape(int index, std::shared_ptr<const Shape> shape) {
  if (index < 0 || index >= static_cast<int>(objects_.size())) throw SceneError("no object " + std::to_string(index));
  if (!shape || shape->faceCount() != objects_[index].shape->faceCount())
    throw SceneError("object '" + objects_[index].name + "': the new shape must have the same faces");
  objects_[index].shape = std::move(shape);
}

int Scene::objectOfSurface(int surface) const {
  for (size_t i = 0; i < objects_.size(); ++i)
    if (surface >= objects_[i].first_surface && surface < objects_[i].first_surface + objects_[i].shape->faceCount())
      return static_cast<int>(i);
  return -1;
}

std::string Scene::surfaceName(int surface) const {
  const int o = objectOfSurface(surface);
  if (o < 0) return "none";
  const auto& obj = objects_[o];
  if (obj.shape->faceCount() == 1) return obj.name;
  return obj.name + "/" + obj.shape->faceName(surface - obj.first_surface);
}

int Scene::surfaceId(const std::string& object, int face) const {
  for (const auto& o : objects_)
    if (o.name == object) {
      if (face < 0 || face >= o.shape->faceCount()) throw SceneError("object '" + object + "' has no face " + std::to_string(face));
      return o.first_surface + face;
    }
  throw SceneError("scene has no object '" + object + "'");
}

bool Scene::intersect(const Ray& ray, double t_min, double t_max, Hit& hit, int* object) const {
  bool found = false;
  Hit h;
  for (size_t i = 0; i < objects_.size(); ++i) {
    if (objects_[i].shape->intersect(ray, t_min, t_max, h)) {
      t_max = h.t;
      hit = h;
      hit.surface = objects_[i].first_surface + h.face;
      if (object) *object = static_cast<int>(i);
      found = true;
    }
  }
  return found;
}

double Scene::distance(const Eigen::Vector3d& X, int* surface, Eigen::Vector3d* closest) const {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& o : objects_) {
    int f = 0;
    const Eigen::Vector3d P = o.shape->closestPoint(X, &f);
    const double d = (P - X).norm();
    if (d < best) {
      best = d;
      if (surface) *surface = o.first_surface + f;
      if (closest) *closest = P;
    }
  }
  return best;
}

bool Scene::occluded(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double eps_mm) const {
  const Eigen::Vector3d d = to - from;
  const double len = d.norm();
  if (len <= 2 * eps_mm) return false;
  Ray r{from, d / len};
  Hit h;
  for (const auto& o : objects_)
    if (o.shape->intersect(r, eps_mm, len - eps_mm, h)) return true;
  return false;
}

}  // namespace moire_pcl
