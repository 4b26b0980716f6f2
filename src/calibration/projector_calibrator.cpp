#include "moire_pcl/calibration/projector_calibrator.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/reconstruction/edge_curves.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <sstream>

namespace moire_pcl {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Points, lines and planes as sums: M = sum [X;1][X;1]^T is all a least-squares plane needs.
using Mat4 = Eigen::Matrix4d;

Mat4 scatter(const std::vector<Eigen::Vector3d>& pts) {
  Mat4 M = Mat4::Zero();
  for (const auto& X : pts) {
    const Eigen::Vector4d h(X.x(), X.y(), X.z(), 1.0);
    M.noalias() += h * h.transpose();
  }
  return M;
}

struct PlaneFit {
  Eigen::Vector4d p = Eigen::Vector4d::Zero();  // unit normal
  double sse = 0;
};

PlaneFit fitPlane(const Mat4& M) {
  const double n = M(3, 3);
  const Eigen::Vector3d c = M.block<3, 1>(0, 3) / n;
  const Eigen::Matrix3d cov = M.topLeftCorner<3, 3>() / n - c * c.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  PlaneFit f;
  const Eigen::Vector3d nrm = es.eigenvectors().col(0);
  f.p << nrm, -nrm.dot(c);
  f.sse = std::max(0.0, es.eigenvalues()[0]) * n;
  return f;
}

double sseOf(const Mat4& M, const Eigen::Vector4d& p) { return std::max(0.0, p.dot(M * p)); }

// Sum of (X - C)(X - C)^T.
Eigen::Matrix3d scatterAbout(const Mat4& M, const Eigen::Vector3d& C) {
  const Eigen::Vector3d s = M.block<3, 1>(0, 3);
  return M.topLeftCorner<3, 3>() - s * C.transpose() - C * s.transpose() + M(3, 3) * C * C.transpose();
}

// Two unit vectors completing `a` to an orthonormal basis.
void basisPerp(const Eigen::Vector3d& a, Eigen::Vector3d& e1, Eigen::Vector3d& e2) {
  const Eigen::Vector3d t = std::abs(a.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ();
  e1 = a.cross(t).normalized();
  e2 = a.cross(e1).normalized();
}

// ---------------------------------------------------------------------------------------------
// One stripe line: the points of one light plane in one plane view.
struct Line {
  int view = 0;
  EdgeType type = EdgeType::Rising;
  Mat4 M = Mat4::Zero();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero(), dir = Eigen::Vector3d::UnitY();
  bool both = false;
  double s = 0;  // position across the view's plane
  int ordinal = 0;
};

void lineGeometry(Line& l) {
  const double n = l.M(3, 3);
  l.centroid = l.M.block<3, 1>(0, 3) / n;
  const Eigen::Matrix3d cov = l.M.topLeftCorner<3, 3>() / n - l.centroid * l.centroid.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  l.dir = es.eigenvectors().col(2);
}

double distanceToLine(const Eigen::Vector3d& X, const Eigen::Vector3d& c, const Eigen::Vector3d& dir) {
  const Eigen::Vector3d r = X - c;
  return (r - r.dot(dir) * dir).norm();
}

struct Curve {
  EdgeType type;
  std::vector<cv::Point2d> px;
};

// Stripe edges of one image as curves: the reconstruction's linker (EdgeCurves, the same stripe
// edge in consecutive rows), then pieces joined across rows where an edge was missed: a piece
// starting within max_gap + 1 rows of another's end, of the same type, and within max_step px per
// row of it, continues the nearest such piece.
std::vector<Curve> linkEdges(const StripeEdges& E, double max_step, int max_gap) {
  EdgeCurveParams cp;
  cp.max_link_px = max_step;
  EdgeCurves curves;
  curves.link(E, cp);
  struct Piece {
    Curve c;
    int first_row, last_row;
    int next = -1;
    bool joined = false;  // continues another piece
  };
  std::vector<Piece> pieces;
  std::vector<int> chain;
  const int cap = E.capacity();
  for (int v = 0; v < E.rows(); ++v)
    for (int k = 0; k < E.count(v); ++k) {
      const std::size_t head = static_cast<std::size_t>(v) * cap + k;
      if (curves.up(head) >= 0) continue;
      curves.curveFrom(head, chain);
      Piece p{Curve{E.row(v)[k].type, {}}, v, v};
      for (int e : chain) {
        const int r = e / cap;
        p.c.px.emplace_back(E.row(r)[e % cap].x, r);
        p.last_row = r;
      }
      pieces.push_back(std::move(p));
    }
  // Pieces are in order of their first row; each looks for a predecessor among the pieces
  // ending in the max_gap + 1 rows above it.
  std::vector<std::vector<int>> ending(E.rows());
  for (std::size_t i = 0; i < pieces.size(); ++i) ending[pieces[i].last_row].push_back(static_cast<int>(i));
  std::vector<char> has_next(pieces.size(), 0);
  for (std::size_t j = 0; j < pieces.size(); ++j) {
    const Piece& b = pieces[j];
    int best = -1;
    double best_d = kInf;
    for (int r = std::max(0, b.first_row - 1 - max_gap); r < b.first_row; ++r)
      for (int i : ending[r]) {
        const Piece& a = pieces[i];
        if (has_next[i] || a.c.type != b.c.type) continue;
        const double d = std::abs(b.c.px.front().x - a.c.px.back().x);
        if (d <= max_step * (b.first_row - r) && d < best_d) {
          best_d = d;
          best = i;
        }
      }
    if (best >= 0) {
      has_next[best] = 1;
      pieces[best].next = static_cast<int>(j);
      pieces[j].joined = true;
    }
  }
  std::vector<Curve> out;
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    if (pieces[i].joined) continue;
    Curve c{pieces[i].c.type, {}};
    for (int q = static_cast<int>(i); q >= 0; q = pieces[q].next)
      c.px.insert(c.px.end(), pieces[q].c.px.begin(), pieces[q].c.px.end());
    out.push_back(std::move(c));
  }
  return out;
}

// Stripe lines of one camera image of a plane view.
std::vector<Line> cameraLines(const StereoMoireRig& rig, bool right_cam, const cv::Mat& img, const Eigen::Vector4d& plane,
                              int view, const ProjectorCalibrator::Params& P, size_t& edge_count) {
  std::vector<Line> out;
  edge_count = 0;
  if (img.empty()) return out;
  const CameraModel& cam = right_cam ? rig.right() : rig.left();
  if (img.size() != cam.imageSize())
    throw ImageError("plane view image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                     " but the rig's cameras are " + std::to_string(cam.width()) + "x" + std::to_string(cam.height()));
  if (img.channels() != 1 || (img.depth() != CV_8U && img.depth() != CV_16U))
    throw ImageError("plane view images must be 8- or 16-bit grayscale");
  StripeEdges edges;
  StripeEdgeDetector(P.edges).detect(img, edges);
  edge_count = edges.total();
  const Eigen::Vector3d origin = right_cam ? rig.rightCentre() : Eigen::Vector3d::Zero();
  const Eigen::Matrix3d Rt = right_cam ? Eigen::Matrix3d(rig.R().transpose()) : Eigen::Matrix3d::Identity();
  const Eigen::Vector3d n = plane.head<3>();
  for (const Curve& c : linkEdges(edges, P.max_link_step_px, P.max_link_gap_rows)) {
    if (static_cast<int>(c.px.size()) < P.min_line_rows) continue;
    std::vector<Eigen::Vector3d> rays;
    cam.backproject(c.px, rays);
    std::vector<Eigen::Vector3d> pts;
    pts.reserve(rays.size());
    for (const auto& r : rays) {
      const Eigen::Vector3d d = Rt * r;
      const double den = n.dot(d);
      if (std::abs(den) < 1e-12) continue;
      const double t = -(n.dot(origin) + plane[3]) / den;
      if (t > 0) pts.push_back(origin + t * d);
    }
    if (static_cast<int>(pts.size()) < P.min_line_rows) continue;
    // Robust line fit: drop points far from the line (a stray edge linked in), refit.
    for (int pass = 0; pass < 2; ++pass) {
      Line l;
      l.M = scatter(pts);
      lineGeometry(l);
      std::vector<double> d(pts.size());
      for (size_t i = 0; i < pts.size(); ++i) d[i] = distanceToLine(pts[i], l.centroid, l.dir);
      std::vector<double> s = d;
      std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
      const double lim = std::max(1e-3, P.outlier_sigmas * 1.4826 * s[s.size() / 2]);
      std::vector<Eigen::Vector3d> keep;
      for (size_t i = 0; i < pts.size(); ++i)
        if (d[i] <= lim) keep.push_back(pts[i]);
      if (keep.size() == pts.size() || pass == 1) {
        pts.swap(keep);
        break;
      }
      pts.swap(keep);
    }
    if (static_cast<int>(pts.size()) < P.min_line_rows) continue;
    Line l;
    l.view = view;
    l.type = c.type;
    l.M = scatter(pts);
    lineGeometry(l);
    out.push_back(l);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Groups of lines (one light plane each) under a correspondence hypothesis.
struct Group {
  Mat4 M = Mat4::Zero();
  std::uint64_t views = 0;
  EdgeType type = EdgeType::Rising;
  int viewCount() const { return __builtin_popcountll(views); }
};

struct Pencil {
  bool ok = false;
  Eigen::Vector3d a = Eigen::Vector3d::UnitY(), C = Eigen::Vector3d::Zero();
  double sse = 0, n = 0;
  std::map<int, Eigen::Vector4d> planes;  // constrained planes, unit normal
  double rms() const { return n > 0 ? std::sqrt(sse / n) : kInf; }
};

Pencil fitPencil(const std::map<int, Group>& groups) {
  Pencil pc;
  std::vector<Eigen::Vector4d> multi;
  for (const auto& [g, grp] : groups)
    if (grp.viewCount() >= 2) multi.push_back(fitPlane(grp.M).p);
  if (multi.size() < 2) return pc;
  Eigen::MatrixXd N(multi.size(), 3);
  for (size_t i = 0; i < multi.size(); ++i) N.row(i) = multi[i].head<3>().transpose();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(N, Eigen::ComputeFullV);
  pc.a = svd.matrixV().col(2).normalized();
  if (pc.a.y() < 0) pc.a = -pc.a;
  Eigen::Matrix3d A = pc.a * pc.a.transpose();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& p : multi) {
    A += p.head<3>() * p.head<3>().transpose();
    b -= p.head<3>() * p[3];
  }
  pc.C = A.ldlt().solve(b);
  Eigen::Vector3d e1, e2;
  basisPerp(pc.a, e1, e2);
  Eigen::Matrix<double, 3, 2> E;
  E << e1, e2;
  for (const auto& [g, grp] : groups) {
    const Eigen::Matrix2d S2 = E.transpose() * scatterAbout(grp.M, pc.C) * E;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S2);
    pc.sse += std::max(0.0, es.eigenvalues()[0]);
    pc.n += grp.M(3, 3);
    const Eigen::Vector3d nrm = E * es.eigenvectors().col(0);
    Eigen::Vector4d p;
    p << nrm, -nrm.dot(pc.C);
    pc.planes[g] = p;
  }
  pc.ok = true;
  return pc;
}

std::map<int, Group> makeGroups(const std::vector<Line>& lines, const std::vector<int>& delta,
                                const std::vector<char>& active) {
  std::map<int, Group> groups;
  for (const Line& l : lines) {
    if (!active[l.view]) continue;
    Group& g = groups[l.ordinal + delta[l.view]];
    g.M += l.M;
    g.views |= std::uint64_t(1) << l.view;
    g.type = l.type;
  }
  return groups;
}

// ---------------------------------------------------------------------------------------------
// Even spacing: around the pencil axis, the light plane of the k-th period's rising (f = 0) or
// falling (f = 1) edge makes the angle beta with tan(beta - alpha) = A + B k + D f, alpha being
// the projector's optical axis. Fitted with weights that turn the residual into mm at the
// points (n r^2 cos^4: n points at RMS distance r from the axis), so that pencil SSE + spacing
// SSE approximates the full pinhole model's SSE.
struct SpacingFit {
  bool ok = false;
  Eigen::Vector3d yp = Eigen::Vector3d::UnitY(), z0 = Eigen::Vector3d::UnitZ(), x0 = Eigen::Vector3d::UnitX();
  double alpha = 0;
  Eigen::Vector3d abd = Eigen::Vector3d::Zero();  // A, B, D
  double sse = kInf;
  std::vector<int> g, k, f;
  std::vector<double> beta, w;
};

void periodIndex(int g, int r0, int& k, int& f) {
  f = ((g - r0) % 2 + 2) % 2;
  k = f ? (g - r0 - 1) / 2 : (g - r0) / 2;
}

double spacingCost(SpacingFit& s, double alpha, Eigen::Vector3d& abd) {
  const size_t n = s.beta.size();
  Eigen::MatrixXd A(n, 3);
  Eigen::VectorXd y(n);
  for (size_t i = 0; i < n; ++i) {
    const double c = std::cos(s.beta[i] - alpha);
    if (c < 0.1) return kInf;
    const double sw = std::sqrt(s.w[i]) * c * c;
    A(i, 0) = sw;
    A(i, 1) = sw * s.k[i];
    A(i, 2) = sw * s.f[i];
    y[i] = sw * std::tan(s.beta[i] - alpha);
  }
  abd = A.colPivHouseholderQr().solve(y);
  return (A * abd - y).squaredNorm();
}

SpacingFit fitSpacing(const std::map<int, Group>& groups, const Pencil& pc, int r0) {
  SpacingFit s;
  if (!pc.ok || groups.size() < 4) return s;
  const Eigen::Vector3d zw = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d e1, e2;
  basisPerp(pc.a, e1, e2);
  Eigen::Matrix<double, 3, 2> E;
  E << e1, e2;
  s.yp = pc.a;
  for (int pass = 0; pass < 2; ++pass) {
    s.z0 = (zw - zw.dot(s.yp) * s.yp).normalized();
    s.x0 = s.yp.cross(s.z0);
    s.beta.clear();
    s.w.clear();
    s.g.clear();
    s.k.clear();
    s.f.clear();
    for (const auto& [g, grp] : groups) {
      const Eigen::Vector3d n = pc.planes.at(g).head<3>();
      Eigen::Vector3d w = s.yp.cross(n);
      if (w.dot(s.z0) < 0) w = -w;
      s.beta.push_back(std::atan2(w.dot(s.x0), w.dot(s.z0)));
      const double r2 = (E.transpose() * scatterAbout(grp.M, pc.C) * E).trace();  // n r^2
      s.w.push_back(r2);
      int k, f;
      periodIndex(g, r0, k, f);
      s.g.push_back(g);
      s.k.push_back(k);
      s.f.push_back(f);
    }
    if (s.beta.back() >= s.beta.front()) break;  // columns grow with the global order
    s.yp = -pc.a;
  }
  double best = kInf;
  Eigen::Vector3d abd;
  for (double a = -1.2; a <= 1.2; a += 0.02) {
    const double c = spacingCost(s, a, abd);
    if (c < best) best = c, s.alpha = a;
  }
  if (!std::isfinite(best)) return s;
  double lo = s.alpha - 0.02, hi = s.alpha + 0.02;
  for (int it = 0; it < 40; ++it) {
    const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
    if (spacingCost(s, m1, abd) < spacingCost(s, m2, abd)) hi = m2;
    else lo = m1;
  }
  s.alpha = 0.5 * (lo + hi);
  s.sse = spacingCost(s, s.alpha, s.abd);
  s.ok = std::isfinite(s.sse);
  return s;
}

// Pencil plus even spacing, as an RMS distance of the points to their planes (mm); infinite when
// the pencil axis misses the hinted projector position.
double hypothesisScore(const std::map<int, Group>& groups, int r0, const ProjectorCalibrator::Params& P) {
  const Pencil pc = fitPencil(groups);
  if (!pc.ok) return kInf;
  if (P.use_centre_hint) {
    const Eigen::Vector3d r = P.centre_hint_mm - pc.C;
    if ((r - r.dot(pc.a) * pc.a).norm() > P.centre_hint_tolerance_mm) return kInf;
  }
  const SpacingFit sf = fitSpacing(groups, pc, r0);
  if (!sf.ok) return kInf;
  return std::sqrt((pc.sse + sf.sse) / pc.n);
}

// ---------------------------------------------------------------------------------------------
// The pinhole model: light plane t (tan of the angle from the projector axis, in the projector's
// x-z plane) is x_p - t z_p = 0; t = A + B k + D f for the k-th period's rising (f = 0) or
// falling (f = 1) edge.
struct ModelParams {
  Eigen::Matrix3d R0 = Eigen::Matrix3d::Identity();  // world -> projector
  Eigen::Vector3d C0 = Eigen::Vector3d::Zero(), e1, e2;
  // theta: c1 c2 w1 w2 w3 A B D
  Eigen::Matrix<double, 8, 1> theta = Eigen::Matrix<double, 8, 1>::Zero();

  Eigen::Matrix3d R(const Eigen::Matrix<double, 8, 1>& th) const {
    const Eigen::Vector3d w = th.segment<3>(2);
    const double ang = w.norm();
    const Eigen::Matrix3d dR =
        ang > 0 ? Eigen::AngleAxisd(ang, w / ang).toRotationMatrix() : Eigen::Matrix3d::Identity();
    return dR * R0;
  }
  Eigen::Vector3d C(const Eigen::Matrix<double, 8, 1>& th) const { return C0 + th[0] * e1 + th[1] * e2; }
  static Eigen::Vector4d plane(const Eigen::Matrix3d& R, const Eigen::Vector3d& C, double t) {
    const Eigen::Vector3d np(1.0, 0.0, -t);
    const double s = np.norm();
    const Eigen::Vector3d n = R.transpose() * np / s;
    Eigen::Vector4d p;
    p << n, -n.dot(C);
    return p;
  }
};

struct GroupTerm {
  int g;
  int k;
  int f;
  Eigen::Matrix4d sqrtM;  // sqrtM * p gives the residuals, |.|^2 = p^T M p
};

Eigen::VectorXd modelResiduals(const ModelParams& mp, const Eigen::Matrix<double, 8, 1>& th,
                               const std::vector<GroupTerm>& terms) {
  const Eigen::Matrix3d R = mp.R(th);
  const Eigen::Vector3d C = mp.C(th);
  Eigen::VectorXd r(4 * terms.size());
  for (size_t i = 0; i < terms.size(); ++i) {
    const double t = th[5] + th[6] * terms[i].k + th[7] * terms[i].f;
    r.segment<4>(4 * i) = terms[i].sqrtM * ModelParams::plane(R, C, t);
  }
  return r;
}

void levenbergMarquardt(const ModelParams& mp, Eigen::Matrix<double, 8, 1>& th, const std::vector<GroupTerm>& terms) {
  const double scale[8] = {1.0, 1.0, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3};
  Eigen::VectorXd r = modelResiduals(mp, th, terms);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  for (int it = 0; it < 100; ++it) {
    Eigen::MatrixXd J(r.size(), 8);
    for (int j = 0; j < 8; ++j) {
      Eigen::Matrix<double, 8, 1> a = th, b = th;
      const double h = 1e-6 * (std::abs(th[j]) + scale[j]);
      a[j] += h;
      b[j] -= h;
      J.col(j) = (modelResiduals(mp, a, terms) - modelResiduals(mp, b, terms)) / (2 * h);
    }
    const Eigen::Matrix<double, 8, 8> H = J.transpose() * J;
    const Eigen::Matrix<double, 8, 1> g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10; ++tries) {
      Eigen::Matrix<double, 8, 8> Hl = H;
      for (int j = 0; j < 8; ++j) Hl(j, j) += lambda * std::max(H(j, j), 1e-12);
      const Eigen::Matrix<double, 8, 1> step = -Hl.ldlt().solve(g);
      const Eigen::Matrix<double, 8, 1> cand = th + step;
      const Eigen::VectorXd rc = modelResiduals(mp, cand, terms);
      const double cc = rc.squaredNorm();
      if (std::isfinite(cc) && cc < cost) {
        const double rel = (cost - cc) / std::max(cost, 1e-300);
        th = cand;
        r = rc;
        cost = cc;
        lambda = std::max(1e-9, lambda * 0.3);
        improved = true;
        if (rel < 1e-12) return;
        break;
      }
      lambda *= 10;
    }
    if (!improved) return;
  }
}

std::string fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
Eigen::Vector4d planeAtDistance(double distance_mm) {
  if (!(distance_mm > 0) || !std::isfinite(distance_mm))
    throw ParameterError("plane distance must be positive, got " + std::to_string(distance_mm));
  return Eigen::Vector4d(0, 0, -1, distance_mm);
}

BoardPlane planeFromBoard(const CameraModel& camera, const cv::Mat& image, const ChessboardDetector::Params& board,
                          double square_mm) {
  if (image.size() != camera.imageSize())
    throw ImageError("board image is " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                     " but the camera is " + std::to_string(camera.width()) + "x" + std::to_string(camera.height()));
  std::vector<cv::Point2f> corners;
  if (!ChessboardDetector(board).detect(image, corners))
    throw CalibrationError("no " + std::to_string(board.board_size.width) + "x" + std::to_string(board.board_size.height) +
                           " chessboard found in the board image");
  std::vector<cv::Point3f> obj;
  for (int j = 0; j < board.board_size.height; ++j)
    for (int i = 0; i < board.board_size.width; ++i)
      obj.emplace_back(static_cast<float>(i * square_mm), static_cast<float>(j * square_mm), 0.0f);
  cv::Mat rvec, tvec;
  const cv::Mat K(camera.cvK()), D = camera.cvDistortion();
  cv::solvePnP(obj, corners, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE);
  cv::solvePnPRefineLM(obj, corners, K, D, rvec, tvec);
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, K, D, proj);
  double s2 = 0;
  for (size_t i = 0; i < proj.size(); ++i) {
    const cv::Point2f d = proj[i] - corners[i];
    s2 += d.dot(d);
  }
  BoardPlane bp;
  bp.rms_px = std::sqrt(s2 / proj.size());
  cv::Mat Rm;
  cv::Rodrigues(rvec, Rm);
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = Rm.at<double>(r, c);
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  bp.board_to_camera.linear() = R;
  bp.board_to_camera.translation() = t;
  Eigen::Vector3d n = R.col(2);
  double d = -n.dot(t);
  if (d < 0) {
    n = -n;
    d = -d;
  }
  bp.plane << n, d;
  return bp;
}

// ---------------------------------------------------------------------------------------------
std::string ProjectorCalibrationResult::report() const {
  std::ostringstream s;
  char b[512];
  for (size_t i = 0; i < views.size(); ++i) {
    const PlaneViewReport& v = views[i];
    std::snprintf(b, sizeof b,
                  "plane view %zu '%s': edges %zu left, %zu right; %d stripe lines (%d seen by both cameras, "
                  "left/right offset %.3f mm); first light plane #%d; RMS to the final planes %.4f mm\n",
                  i + 1, v.name.c_str(), v.edges_left, v.edges_right, v.lines, v.lines_both, v.stereo_offset_mm,
                  v.first_plane, v.model_rms_mm);
    s << b;
  }
  std::snprintf(b, sizeof b,
                "stripe correspondence: pencil RMS %.4f mm, runner-up %s times worse\n", pencil_rms_mm,
                std::isfinite(correspondence_margin) ? fmt("%.1f", correspondence_margin).c_str() : "(none)");
  s << b;
  size_t multi = 0;
  for (const auto& p : planes) multi += p.views >= 2;
  std::snprintf(b, sizeof b,
                "light planes: %zu seen, %zu in two or more views: plane-fit RMS %.4f mm (worst plane %.4f mm)\n",
                planes.size(), multi, plane_fit_rms_mm, plane_fit_worst_rms_mm);
  s << b;
  for (const auto& p : planes) {
    std::snprintf(b, sizeof b, "  plane %2d %-7s views %d points %6zu  fit RMS %s  model RMS %.4f mm\n", p.index,
                  p.edge == EdgeType::Rising ? "rising" : "falling", p.views, p.points,
                  std::isfinite(p.rms_mm) ? fmt("%.4f mm", p.rms_mm).c_str() : "   -     ", p.model_rms_mm);
    s << b;
  }
  const Eigen::Vector3d c = projector.centre();
  const FringePattern& f = projector.pattern();
  std::snprintf(b, sizeof b,
                "pinhole projector: model RMS %.4f mm -> %s\n  centre (%.2f, %.2f, %.2f) mm, stripe axis (%.4f, %.4f, "
                "%.4f), optical axis (%.4f, %.4f, %.4f)\n  %dx%d px, fx %.2f px%s, cx %.2f px; pattern period %.3f px, "
                "duty %.3f, offset %.3f px\n",
                model_rms_mm, pinhole ? "written as the rig's projector" : "not used: the rig gets the light planes",
                c.x(), c.y(), c.z(), axis_direction.x(), axis_direction.y(), axis_direction.z(), projector.axis().x(),
                projector.axis().y(), projector.axis().z(), projector.width(), projector.height(), projector.K()(0, 0),
                focal_given ? "" : " (assumed)", projector.K()(0, 2), f.period_px, f.duty, f.offset_px);
  s << b;
  return s.str();
}

ProjectorCalibrator::ProjectorCalibrator() : ProjectorCalibrator(Params()) {}

ProjectorCalibrator::ProjectorCalibrator(const Params& p) : params_(p) {
  if (p.min_line_rows < 3 || !(p.max_link_step_px > 0) || p.max_link_gap_rows < 0)
    throw ParameterError("projector calibration: min_line_rows >= 3, max_link_step_px > 0, max_link_gap_rows >= 0");
  if (!(p.outlier_sigmas > 0) || !(p.merge_distance_mm > 0) || p.beam_width < 2 || p.min_common_lines < 1)
    throw ParameterError("projector calibration: outlier_sigmas, merge_distance_mm > 0, beam_width >= 2, min_common_lines >= 1");
  if (p.use_centre_hint && (!p.centre_hint_mm.allFinite() || !(p.centre_hint_tolerance_mm > 0)))
    throw ParameterError("projector calibration: the centre hint must be finite with a positive tolerance");
  if (!(p.min_correspondence_margin >= 1) || !(p.max_pencil_rms_mm > 0) || !(p.max_model_rms_mm > 0))
    throw ParameterError("projector calibration: min_correspondence_margin >= 1, max_pencil_rms_mm and max_model_rms_mm > 0");
  if (p.projector_width <= 0 || p.projector_height <= 0 || p.projector_focal_px < 0 || p.pattern_period_px < 0)
    throw ParameterError("projector calibration: projector size positive, focal length and period >= 0");
}

ProjectorCalibrationResult ProjectorCalibrator::calibrate(const StereoMoireRig& cameras,
                                                          const std::vector<PlaneObservation>& obs) const {
  const Params& P = params_;
  cameras.validate();
  const int V = static_cast<int>(obs.size());
  if (V < 2)
    throw CalibrationError("the projector calibration needs stripe images of at least two planes (got " +
                           std::to_string(V) + "); three or more distances make the stripe correspondence certain");
  if (V > 64) throw CalibrationError("at most 64 plane views");
  ProjectorCalibrationResult res;
  res.views.resize(V);

  // 1. Stripe lines per view (left and right camera merged).
  std::vector<Line> lines;
  for (int v = 0; v < V; ++v) {
    PlaneViewReport& rep = res.views[v];
    rep.name = obs[v].name.empty() ? "view " + std::to_string(v + 1) : obs[v].name;
    Eigen::Vector4d plane = obs[v].plane;
    const double nn = plane.head<3>().norm();
    if (!(nn > 0) || !plane.allFinite()) throw ParameterError("plane view '" + rep.name + "': invalid plane");
    plane /= nn;
    if (obs[v].left.empty() && obs[v].right.empty())
      throw ImageError("plane view '" + rep.name + "' has no image");
    std::vector<Line> L = cameraLines(cameras, false, obs[v].left, plane, v, P, rep.edges_left);
    std::vector<Line> R = cameraLines(cameras, true, obs[v].right, plane, v, P, rep.edges_right);
    // Left and right lines of one light plane coincide in 3D.
    auto dist = [](const Line& a, const Line& b) {
      const double n = b.M(3, 3);
      const Eigen::Matrix3d cov = b.M.topLeftCorner<3, 3>() / n - b.centroid * b.centroid.transpose();
      const double half = std::sqrt(std::max(0.0, b.dir.dot(cov * b.dir))) * 1.5;
      double s = 0;
      for (double k : {-1.0, 0.0, 1.0}) s += distanceToLine(b.centroid + k * half * b.dir, a.centroid, a.dir);
      return s / 3;
    };
    std::vector<int> bestL(R.size(), -1), bestR(L.size(), -1);
    std::vector<double> dR(R.size(), kInf), dL(L.size(), kInf);
    for (size_t j = 0; j < R.size(); ++j)
      for (size_t i = 0; i < L.size(); ++i) {
        if (L[i].type != R[j].type) continue;
        const double d = dist(L[i], R[j]);
        if (d < dR[j]) dR[j] = d, bestL[j] = static_cast<int>(i);
        if (d < dL[i]) dL[i] = d, bestR[i] = static_cast<int>(j);
      }
    std::vector<Line> merged;
    std::vector<char> used_r(R.size(), 0);
    double off2 = 0;
    for (size_t i = 0; i < L.size(); ++i) {
      Line l = L[i];
      const int j = bestR[i];
      if (j >= 0 && bestL[j] == static_cast<int>(i) && dL[i] < P.merge_distance_mm) {
        l.M += R[j].M;
        l.both = true;
        used_r[j] = 1;
        off2 += dL[i] * dL[i];
        ++rep.lines_both;
        lineGeometry(l);
      }
      merged.push_back(l);
    }
    for (size_t j = 0; j < R.size(); ++j)
      if (!used_r[j]) merged.push_back(R[j]);
    if (rep.lines_both) rep.stereo_offset_mm = std::sqrt(off2 / rep.lines_both);
    if (merged.size() < 3)
      throw CalibrationError("plane view '" + rep.name + "': only " + std::to_string(merged.size()) +
                             " stripe lines found (edges: " + std::to_string(rep.edges_left) + " left, " +
                             std::to_string(rep.edges_right) + " right); is the plane lit by the stripes and in focus?");
    // Order across the plane: along (mean line direction x plane normal), towards +x.
    Eigen::Vector3d m = Eigen::Vector3d::Zero(), centre = Eigen::Vector3d::Zero();
    double wsum = 0;
    for (const Line& l : merged) {
      m += l.dir.dot(merged[0].dir) >= 0 ? l.dir : Eigen::Vector3d(-l.dir);
      centre += l.M(3, 3) * l.centroid;
      wsum += l.M(3, 3);
    }
    centre /= wsum;
    Eigen::Vector3d across = m.normalized().cross(plane.head<3>()).normalized();
    if (across.x() < 0) across = -across;
    for (Line& l : merged) {
      const Eigen::Vector3d q = l.centroid + (centre - l.centroid).dot(l.dir) * l.dir;
      l.s = (q - centre).dot(across);
    }
    std::sort(merged.begin(), merged.end(), [](const Line& a, const Line& b) { return a.s < b.s; });
    // Ordinals: rising and falling edges alternate; a skipped edge leaves a gap. The period
    // along the plane is the span of three alternating lines.
    std::vector<double> spans;
    for (size_t i = 0; i + 2 < merged.size(); ++i)
      if (merged[i].type != merged[i + 1].type && merged[i + 1].type != merged[i + 2].type)
        spans.push_back(merged[i + 2].s - merged[i].s);
    double period = 0;
    if (!spans.empty()) {
      std::nth_element(spans.begin(), spans.begin() + spans.size() / 2, spans.end());
      period = spans[spans.size() / 2];
    }
    merged[0].ordinal = 0;
    for (size_t i = 0; i + 1 < merged.size(); ++i) {
      const double g = merged[i + 1].s - merged[i].s;
      int n;
      if (merged[i].type == merged[i + 1].type)
        n = period > 0 ? 2 * std::max(1, static_cast<int>(std::lround(g / period))) : 2;
      else
        n = period > 0 ? 2 * std::max(0, static_cast<int>(std::lround(g / period - 0.5))) + 1 : 1;
      merged[i + 1].ordinal = merged[i].ordinal + n;
    }
    rep.lines = static_cast<int>(merged.size());
    lines.insert(lines.end(), merged.begin(), merged.end());
  }

  // 2. Stripe correspondence: a beam search over the index shift of each view.
  std::vector<int> count(V, 0), max_ord(V, 0);
  std::vector<EdgeType> type0(V, EdgeType::Rising);
  for (const Line& l : lines) {
    ++count[l.view];
    if (l.ordinal == 0) type0[l.view] = l.type;
    max_ord[l.view] = std::max(max_ord[l.view], l.ordinal);
  }
  std::vector<int> order(V);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return count[a] > count[b]; });
  const int r0 = type0[order[0]] == EdgeType::Rising ? 0 : 1;  // parity of the rising edges' global order
  struct Hyp {
    std::vector<int> delta;
    double score = 0;
  };
  std::vector<Hyp> beam{Hyp{std::vector<int>(V, 0), 0.0}};
  std::vector<char> active(V, 0);
  active[order[0]] = 1;
  for (int step = 1; step < V; ++step) {
    const int v = order[step];
    std::vector<Hyp> cand;
    for (const Hyp& h : beam) {
      std::vector<char> present;  // global ordinals of the views so far, offset by lo
      int lo = 1 << 30, hi = -(1 << 30);
      for (const Line& l : lines)
        if (active[l.view]) {
          lo = std::min(lo, l.ordinal + h.delta[l.view]);
          hi = std::max(hi, l.ordinal + h.delta[l.view]);
        }
      present.assign(hi - lo + 1, 0);
      for (const Line& l : lines)
        if (active[l.view]) present[l.ordinal + h.delta[l.view] - lo] = 1;
      const bool odd = type0[v] != type0[order[0]];
      for (int d = lo - max_ord[v]; d <= hi; ++d) {
        if ((std::abs(d) % 2 == 1) != odd) continue;
        int common = 0;
        for (const Line& l : lines)
          if (l.view == v) {
            const int g = l.ordinal + d - lo;
            common += g >= 0 && g < static_cast<int>(present.size()) && present[g];
          }
        if (common < P.min_common_lines) continue;
        Hyp nh = h;
        nh.delta[v] = d;
        std::vector<char> act = active;
        act[v] = 1;
        nh.score = hypothesisScore(makeGroups(lines, nh.delta, act), r0, P);
        if (!std::isfinite(nh.score)) continue;
        cand.push_back(std::move(nh));
      }
    }
    if (cand.empty())
      throw CalibrationError("plane view '" + res.views[v].name + "' shares fewer than " +
                             std::to_string(P.min_common_lines) + " stripe lines with the other views under any " +
                             (P.use_centre_hint ? "correspondence that puts the projector near the given position"
                                                : "correspondence") +
                             "; use planes closer together");
    std::sort(cand.begin(), cand.end(), [](const Hyp& a, const Hyp& b) { return a.score < b.score; });
    if (static_cast<int>(cand.size()) > P.beam_width) cand.resize(P.beam_width);
    beam.swap(cand);
    active[v] = 1;
  }
  const Hyp best = beam[0];
  res.correspondence_margin = beam.size() > 1 ? beam[1].score / std::max(beam[0].score, 1e-12) : kInf;
  if (best.score > P.max_pencil_rms_mm)
    throw CalibrationError("no consistent stripe correspondence between the plane views: the best has its light planes " +
                           fmt("%.3f", best.score) +
                           " mm RMS off a common projector axis; check the plane distances or poses and the camera calibration");
  if (res.correspondence_margin < P.min_correspondence_margin)
    throw CalibrationError("the stripe correspondence between the plane views is ambiguous: the best two candidates fit "
                           "nearly alike (RMS " + fmt("%.4f", beam[0].score) + " vs " + fmt("%.4f", beam[1].score) +
                           " mm). Parallel planes at two distances (or three in simple ratios such as 400/500/600) "
                           "cannot tell stripe orders apart; add a plane at another distance (e.g. 420, 500, 610 mm), "
                           "a tilted plane, or give the projector's rough position");

  // 3. Light planes, one by one and as a pencil.
  std::map<int, Group> groups = makeGroups(lines, best.delta, std::vector<char>(V, 1));
  int g0 = groups.begin()->first;
  if (((g0 - r0) % 2 + 2) % 2) --g0;  // shift by an even number: rising edges keep even indices
  {
    std::map<int, Group> shifted;
    for (auto& [g, grp] : groups) shifted[g - g0] = grp;
    groups.swap(shifted);
  }
  std::vector<int> delta = best.delta;
  for (int& d : delta) d -= g0;
  for (int v = 0; v < V; ++v) {
    int mn = 1 << 30;
    for (const Line& l : lines)
      if (l.view == v) mn = std::min(mn, l.ordinal + delta[v]);
    res.views[v].first_plane = mn;
  }
  const Pencil pencil = fitPencil(groups);
  res.pencil_rms_mm = pencil.rms();
  double sse_multi = 0, n_multi = 0;
  for (const auto& [g, grp] : groups) {
    LightPlaneFit f;
    f.index = g;
    f.edge = grp.type;
    f.views = grp.viewCount();
    f.points = static_cast<size_t>(grp.M(3, 3));
    if (f.views >= 2) {
      const PlaneFit pf = fitPlane(grp.M);
      f.plane = pf.p;
      f.rms_mm = std::sqrt(pf.sse / grp.M(3, 3));
      sse_multi += pf.sse;
      n_multi += grp.M(3, 3);
      res.plane_fit_worst_rms_mm = std::max(res.plane_fit_worst_rms_mm, f.rms_mm);
    } else {
      f.plane = pencil.planes.at(g);
    }
    res.planes.push_back(f);
  }
  res.plane_fit_rms_mm = n_multi > 0 ? std::sqrt(sse_multi / n_multi) : kNaN;

  // 4. The pinhole model. Projector frame: y = the pencil axis; z = optical axis (alpha from the
  // spacing fit); x = y cross z, columns increasing with the global order.
  ModelParams mp;
  const SpacingFit sf = fitSpacing(groups, pencil, 0);
  if (!sf.ok) throw CalibrationError("the light planes do not form an evenly spaced fan (too few planes?)");
  const Eigen::Vector3d yp = sf.yp, z0 = sf.z0, x0 = sf.x0;
  const double best_alpha = sf.alpha;
  const Eigen::Vector3d abd = sf.abd;
  const std::vector<int>& ks = sf.k;
  const std::vector<int>& fs = sf.f;
  const Eigen::Vector3d zp = std::cos(best_alpha) * z0 + std::sin(best_alpha) * x0;
  const Eigen::Vector3d xp = yp.cross(zp);
  mp.R0.row(0) = xp.transpose();
  mp.R0.row(1) = yp.transpose();
  mp.R0.row(2) = zp.transpose();
  mp.C0 = pencil.C;
  basisPerp(yp, mp.e1, mp.e2);
  mp.theta.setZero();
  mp.theta.segment<3>(5) = abd;
  std::vector<GroupTerm> terms;
  {
    size_t i = 0;
    for (const auto& [g, grp] : groups) {
      GroupTerm t;
      t.g = g;
      t.k = ks[i];
      t.f = fs[i];
      Eigen::SelfAdjointEigenSolver<Mat4> es(grp.M);
      t.sqrtM = es.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
      terms.push_back(t);
      ++i;
    }
  }
  levenbergMarquardt(mp, mp.theta, terms);
  const Eigen::Matrix3d Rp = mp.R(mp.theta);
  Eigen::Vector3d Cp = mp.C(mp.theta);
  const Eigen::Vector3d axis = Rp.row(1).transpose();
  Cp -= Cp.dot(axis) * axis;  // the point of the axis nearest the left camera
  res.axis_point = Cp;
  res.axis_direction = axis.y() < 0 ? Eigen::Vector3d(-axis) : axis;
  const double A = mp.theta[5], B = mp.theta[6], D = mp.theta[7];
  double fx = P.projector_width;
  res.focal_given = false;
  if (P.pattern_period_px > 0 && B > 0) {
    fx = P.pattern_period_px / B;
    res.focal_given = true;
  } else if (P.projector_focal_px > 0) {
    fx = P.projector_focal_px;
    res.focal_given = true;
  }
  double tmin = kInf, tmax = -kInf;
  for (size_t i = 0; i < ks.size(); ++i) {
    const double t = A + B * ks[i] + D * fs[i];
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
  }
  const double W = P.projector_width, H = P.projector_height;
  const double cx = (W - 1) / 2 - fx * 0.5 * (tmin + tmax);
  FringePattern pat;
  pat.type = PatternType::Stripes;
  pat.period_px = fx * B;
  pat.duty = B != 0 ? D / B : kNaN;
  double off = cx + fx * A;
  if (pat.period_px > 0) off -= std::floor(off / pat.period_px) * pat.period_px;
  pat.offset_px = off;
  Eigen::Matrix3d Kp;
  Kp << fx, 0, cx, 0, fx, (H - 1) / 2, 0, 0, 1;
  res.projector = ProjectorModel(Kp, Rp, -Rp * Cp, P.projector_width, P.projector_height, pat);

  // Residuals to the model's planes, through ProjectorModel itself.
  double sse_model = 0, n_all = 0;
  bool inside = true;
  std::map<int, Eigen::Vector4d> model_planes;
  {
    size_t i = 0;
    for (auto& f : res.planes) {
      const double u = cx + fx * (A + B * ks[i] + D * fs[i]);
      inside = inside && u > -0.5 && u < W - 0.5;
      const Eigen::Vector4d p = res.projector.columnPlane(u);
      model_planes[f.index] = p;
      const Mat4& M = groups.at(f.index).M;
      const double sse = sseOf(M, p);
      f.model_rms_mm = std::sqrt(sse / M(3, 3));
      sse_model += sse;
      n_all += M(3, 3);
      ++i;
    }
  }
  res.model_rms_mm = std::sqrt(sse_model / n_all);
  for (int v = 0; v < V; ++v) {
    double s = 0, n = 0;
    for (const Line& l : lines)
      if (l.view == v) {
        s += sseOf(l.M, model_planes.at(l.ordinal + delta[v]));
        n += l.M(3, 3);
      }
    res.views[v].model_rms_mm = n > 0 ? std::sqrt(s / n) : kNaN;
  }
  const bool valid = pat.period_px > 0 && pat.duty > 0 && pat.duty < 1 && inside && res.projector.axis().z() > 0;
  res.pinhole = valid && res.model_rms_mm <= P.max_model_rms_mm;
  if (P.output == Params::Output::Pinhole) {
    if (!valid)
      throw CalibrationError("the pinhole projector model cannot describe these light planes (period " +
                             fmt("%.3f", pat.period_px) + " px, duty " + fmt("%.3f", pat.duty) +
                             (inside ? "" : ", stripes outside the projector image: give its focal length") + ")");
    res.pinhole = true;
  } else if (P.output == Params::Output::LightPlanes) {
    res.pinhole = false;
  }

  res.rig = cameras;
  res.rig.clearProjector();
  if (res.pinhole) {
    res.rig.setProjector(res.projector);
  } else {
    std::vector<LightPlane> lp;
    for (const auto& f : res.planes) {
      if (f.views < 2) continue;
      LightPlane p;
      p.coefficients = f.plane;
      p.edge = f.edge;
      lp.push_back(p);
    }
    if (lp.empty()) throw CalibrationError("no light plane was seen in two plane views");
    res.rig.setLightPlanes(lp);
  }
  res.rig.validate();
  return res;
}

}  // namespace moire_pcl
