#pragma once
/// \file Scenes for the virtual rig: planes, boxes, cylinders, spheres and triangle meshes, in the
/// left-camera frame (mm), with Lambertian albedo. Ray casting only; no reconstruction here.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <vector>

namespace moire_pcl {

/// A ray X(t) = origin + t * dir (dir need not be unit length; t is in units of |dir|).
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d dir = Eigen::Vector3d::UnitZ();
};

/// Nearest intersection of a ray with a shape.
struct Hit {
  double t = 0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, facing the ray origin
  int face = 0;      ///< shape-local face number (box faces, cylinder side/caps, triangles)
  int surface = -1;  ///< scene-wide surface id (set by Scene)
};

/// A geometric primitive.
class Shape {
 public:
  virtual ~Shape() = default;
  /// Nearest hit with t in (t_min, t_max); false if none.
  virtual bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const = 0;
  /// Nearest point of the shape's surface to X, and its face.
  virtual Eigen::Vector3d closestPoint(const Eigen::Vector3d& X, int* face = nullptr) const = 0;
  /// Number of distinct surfaces (faces) the shape reports.
  virtual int faceCount() const { return 1; }
  virtual std::string faceName(int face) const;
};

/// Infinite plane n.X + d = 0, or a rectangle on it when half extents are given.
class PlaneShape : public Shape {
 public:
  explicit PlaneShape(const Eigen::Vector4d& plane);
  /// Rectangle centred at `centre`, spanned by unit axes u, v (normal = u x v), half sizes hu, hv.
  PlaneShape(const Eigen::Vector3d& centre, const Eigen::Vector3d& u, const Eigen::Vector3d& v, double hu, double hv);
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const override;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& X, int* face = nullptr) const override;

 private:
  Eigen::Vector3d n_, c_, u_, v_;
  double d_ = 0, hu_ = -1, hv_ = -1;
};

/// Oriented box: centre, rotation (columns = box axes in the left frame), full sizes.
/// Faces: 0 -x, 1 +x, 2 -y, 3 +y, 4 -z (front, towards the cameras when unrotated), 5 +z.
class BoxShape : public Shape {
 public:
  BoxShape(const Eigen::Vector3d& centre, const Eigen::Vector3d& size,
           const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity());
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const override;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& X, int* face = nullptr) const override;
  int faceCount() const override { return 6; }
  std::string faceName(int face) const override;

 private:
  Eigen::Vector3d c_, half_;
  Eigen::Matrix3d R_;
};

/// Finite cylinder: axis through `base` along unit `axis`, radius, length; caps closed.
/// Faces: 0 side, 1 base cap, 2 top cap.
class CylinderShape : public Shape {
 public:
  CylinderShape(const Eigen::Vector3d& base, const Eigen::Vector3d& axis, double radius, double length);
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const override;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& X, int* face = nullptr) const override;
  int faceCount() const override { return 3; }
  std::string faceName(int face) const override;

 private:
  Eigen::Vector3d b_, a_;
  double r_, len_;
};

class SphereShape : public Shape {
 public:
  SphereShape(const Eigen::Vector3d& centre, double radius);
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const override;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& X, int* face = nullptr) const override;

 private:
  Eigen::Vector3d c_;
  double r_;
};

/// Triangle mesh (vertices in mm, left frame), intersected through a bounding-volume hierarchy.
/// Reported as one surface.
class MeshShape : public Shape {
 public:
  MeshShape(std::vector<Eigen::Vector3d> vertices, std::vector<Eigen::Vector3i> triangles);
  /// Loads a PLY or OBJ mesh through PCL; `scale` converts file units to mm, `pose` places it.
  static std::shared_ptr<MeshShape> load(const std::string& path, double scale = 1.0,
                                         const Eigen::Isometry3d& pose = Eigen::Isometry3d::Identity());
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const override;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& X, int* face = nullptr) const override;
  size_t triangleCount() const { return tris_.size(); }

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int left = -1, right = -1, first = 0, count = 0;
  };
  int build(int first, int count, int depth);
  std::vector<Eigen::Vector3d> v_;
  std::vector<Eigen::Vector3i> tris_;
  std::vector<Node> nodes_;
};

/// A shape moved by a rigid transform (X_outer = pose * X_shape), for moving objects and for
/// seeing a world scene from a moving rig.
class TransformedShape : public Shape {
 public:
  TransformedShape(std::shared_ptr<const Shape> shape, const Eigen::Isometry3d& pose);
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit) const override;
  Eigen::Vector3d closestPoint(const Eigen::Vector3d& X, int* face = nullptr) const override;
  int faceCount() const override { return shape_->faceCount(); }
  std::string faceName(int face) const override { return shape_->faceName(face); }

 private:
  std::shared_ptr<const Shape> shape_;
  Eigen::Isometry3d pose_, inv_;
};

/// A surface texture: albedo as a function of the 3D point (lets tests add albedo edges).
struct AlbedoTexture {
  enum class Kind { Uniform, VerticalBands, Checker } kind = Kind::Uniform;
  double albedo = 0.8;      ///< base albedo in [0, 1]
  double albedo2 = 0.4;     ///< second albedo of bands / checker
  double period_mm = 40.0;  ///< band / checker period
  /// Optional frame of the pattern on the surface (a tilted calibration board): when set, the
  /// pattern is a function of ((X - origin).axis_u, (X - origin).axis_v) instead of (X.x, X.y).
  /// A checker with period 2 s then has square corners at origin + i s axis_u + j s axis_v.
  bool local_frame = false;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX(), axis_v = Eigen::Vector3d::UnitY();
  double value(const Eigen::Vector3d& X) const;
};

/// One object of a scene.
struct SceneObject {
  std::string name;
  std::shared_ptr<const Shape> shape;
  AlbedoTexture albedo;
  int first_surface = 0;  ///< scene-wide id of the shape's face 0
};

/// A set of objects with scene-wide surface ids.
class Scene {
 public:
  /// Adds an object and returns its index.
  int add(const std::string& name, std::shared_ptr<const Shape> shape, const AlbedoTexture& albedo = {});
  int add(const std::string& name, std::shared_ptr<const Shape> shape, double albedo) {
    AlbedoTexture t;
    t.albedo = albedo;
    return add(name, std::move(shape), t);
  }
  const std::vector<SceneObject>& objects() const { return objects_; }
  int surfaceCount() const { return surface_count_; }
  /// "object/face", e.g. "box/front (-z)".
  std::string surfaceName(int surface) const;
  /// Object index owning a surface id (-1 for none).
  int objectOfSurface(int surface) const;
  /// The surface id of `face` of the named object (throws SceneError when unknown).
  int surfaceId(const std::string& object, int face = 0) const;

  /// The same scene with every object moved by `T` (X' = T X), e.g. a world scene expressed in
  /// the frame of a rig at pose T^-1. Surface ids and names are kept. Textures are evaluated in
  /// the frame the scene is rendered in, so they stay put while objects move.
  Scene transformed(const Eigen::Isometry3d& T) const;
  /// Replaces the shape of object `index` (same face count), keeping its id, name and albedo.
  void setShape(int index, std::shared_ptr<const Shape> shape);

  /// Nearest hit, with `object` set to the object index. False when the ray escapes.
  bool intersect(const Ray& ray, double t_min, double t_max, Hit& hit, int* object = nullptr) const;
  /// Distance from X to the nearest surface of the scene; `surface` receives its id.
  double distance(const Eigen::Vector3d& X, int* surface = nullptr, Eigen::Vector3d* closest = nullptr) const;
  /// True when anything lies strictly between `from` and `to` (shadow and visibility test).
  bool occluded(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double eps_mm = 1e-3) const;

 private:
  std::vector<SceneObject> objects_;
  int surface_count_ = 0;
};

}  // namespace moire_pcl
