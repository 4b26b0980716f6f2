#include "moire_pcl/geometry/stereo_moire_rig.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/atomic_file.h"

#include <Eigen/LU>
#include <opencv2/core/persistence.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string_view>
#include <limits>
#include <sstream>

namespace moire_pcl {

namespace {

std::string shape(const cv::Mat& m) { return std::to_string(m.rows) + "x" + std::to_string(m.cols); }

bool allFinite(const cv::Mat& m) {
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c)
      if (!std::isfinite(m.at<double>(r, c))) return false;
  return true;
}

// Reads a numeric matrix (an opencv-matrix node, or a plain sequence of numbers as one row).
cv::Mat readMatrix(const cv::FileNode& node, const std::string& key) {
  cv::Mat m;
  if (node.isSeq()) {
    std::vector<double> v;
    for (const auto& e : node) {
      if (!e.isReal() && !e.isInt()) throw RigError(key, "expected a matrix or a list of numbers");
      v.push_back(static_cast<double>(e));
    }
    m = cv::Mat(v, true).reshape(1, 1);
  } else {
    // OpenCV allocates rows x cols before it counts the data: "rows: 1000000000" under three
    // values asked for gigabytes (found by fuzz/fuzz_rig_file). So the claim is checked first.
    if (!node.isMap()) throw RigError(key, "expected an opencv-matrix");
    const cv::FileNode rows = node["rows"], cols = node["cols"], dt = node["dt"], data = node["data"];
    if (!rows.isInt() || !cols.isInt() || !dt.isString() || !(data.isSeq() || data.empty()))
      throw RigError(key, "expected an opencv-matrix (integer rows and cols, dt, a list of data)");
    const long long r = static_cast<int>(rows), c = static_cast<int>(cols);
    const std::string type = static_cast<std::string>(dt);
    const long long channels = std::max(1, std::atoi(type.c_str()));  // "3d": 3 channels, "d": 1
    if (r < 1 || c < 1 || r * c * channels != static_cast<long long>(data.size()))
      throw RigError(key, "rows x cols = " + std::to_string(r) + " x " + std::to_string(c) + " does not match the " +
                              std::to_string(data.size()) + " values of its data");
    try {
      node >> m;
    } catch (const cv::Exception&) {
      throw RigError(key, "expected an opencv-matrix");
    }
    if (m.empty()) throw RigError(key, "expected an opencv-matrix");
  }
  if (m.channels() != 1) throw RigError(key, "expected a single-channel matrix");
  m.convertTo(m, CV_64F);
  if (!allFinite(m)) throw RigError(key, "contains a non-finite value");
  return m;
}

cv::Mat required(const cv::FileStorage& fs, const std::string& key, int rows, int cols) {
  const cv::FileNode n = fs[key];
  if (n.empty()) throw RigError(key, "missing");
  cv::Mat m = readMatrix(n, key);
  // Vectors may be stored as rows or columns, and a plain list of numbers holds a matrix row by
  // row ("M1: [fx, 0, cx, 0, fy, cy, 0, 0, 1]").
  const bool flat = n.isSeq() || m.rows == 1 || m.cols == 1;
  if (flat && m.total() == static_cast<size_t>(rows * cols)) m = m.reshape(1, rows);
  if (m.rows != rows || m.cols != cols)
    throw RigError(key, "expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                            " matrix, got " + shape(m));
  return m;
}

int requiredInt(const cv::FileStorage& fs, const std::string& key) {
  const cv::FileNode n = fs[key];
  if (n.empty()) throw RigError(key, "missing");
  if (!n.isInt()) throw RigError(key, "expected an integer");
  return static_cast<int>(n);
}

double requiredReal(const cv::FileStorage& fs, const std::string& key) {
  const cv::FileNode n = fs[key];
  if (n.empty()) throw RigError(key, "missing");
  if (!n.isInt() && !n.isReal()) throw RigError(key, "expected a number");
  const double v = static_cast<double>(n);
  if (!std::isfinite(v)) throw RigError(key, "is not finite");
  return v;
}

std::vector<double> readDistortion(const cv::FileStorage& fs, const std::string& key) {
  const cv::FileNode n = fs[key];
  if (n.empty()) return {};
  cv::Mat m = readMatrix(n, key);
  if (m.rows != 1 && m.cols != 1) throw RigError(key, "expected a 1xN vector, got " + shape(m));
  const size_t count = m.total();
  if (count != 4 && count != 5 && count != 8 && count != 12 && count != 14)
    throw RigError(key, "expected 4, 5, 8, 12 or 14 coefficients, got " + std::to_string(count));
  m = m.reshape(1, 1);
  return std::vector<double>(m.begin<double>(), m.end<double>());
}

Eigen::Matrix3d toEigen3(const cv::Mat& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m.at<double>(r, c);
  return e;
}
Eigen::Vector3d toEigenVec3(const cv::Mat& m) {
  return {m.at<double>(0), m.at<double>(1), m.at<double>(2)};
}
cv::Mat toCv(const Eigen::MatrixXd& e) {
  cv::Mat m(static_cast<int>(e.rows()), static_cast<int>(e.cols()), CV_64F);
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) m.at<double>(r, c) = e(r, c);
  return m;
}

void checkCameraMatrix(const Eigen::Matrix3d& K, const std::string& key) {
  if (!K.allFinite()) throw RigError(key, "contains a non-finite value");
  if (std::abs(K.determinant()) < 1e-9) throw RigError(key, "is singular");
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0)) throw RigError(key, "focal lengths must be positive");
  if (K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || std::abs(K(2, 2) - 1.0) > 1e-9)
    throw RigError(key, "must have the form [fx s cx; 0 fy cy; 0 0 1]");
}

void checkRotation(const Eigen::Matrix3d& R, const std::string& key) {
  if (!R.allFinite()) throw RigError(key, "contains a non-finite value");
  const double orth = (R * R.transpose() - Eigen::Matrix3d::Identity()).norm();
  if (orth > 1e-5 || std::abs(R.determinant() - 1.0) > 1e-5) {
    std::ostringstream s;
    s << "is not a rotation matrix (|R R^T - I| = " << orth << ", det = " << R.determinant() << ")";
    throw RigError(key, s.str());
  }
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// A width or height: positive, and small enough that the buffers sized by it can exist.
void checkSize(int v, const std::string& key) {
  if (v <= 0) throw RigError(key, "must be positive, got " + std::to_string(v));
  if (v > rig_limits::kMaxImageSize)
    throw RigError(key, "must be at most " + std::to_string(rig_limits::kMaxImageSize) + ", got " + std::to_string(v));
}

void checkImageSize(int w, int h) {
  checkSize(w, "image_width");
  checkSize(h, "image_height");
  if (static_cast<long long>(w) * h > rig_limits::kMaxImagePixels)
    throw RigError("image_width", "image_width x image_height = " + std::to_string(static_cast<long long>(w) * h) +
                                      " pixels, more than " + std::to_string(rig_limits::kMaxImagePixels));
}

// The projector's size and pattern against rig_limits, before its light planes are built: the
// number of planes follows from projector_width / pattern_period, so a tiny period is runaway work.
void checkProjectorBounds(int width, int height, const FringePattern& f) {
  using namespace rig_limits;
  checkSize(width, "projector_width");
  checkSize(height, "projector_height");
  if (!std::isfinite(f.period_px) || !(f.period_px > 0))
    throw RigError("pattern_period", "must be positive, got " + num(f.period_px));
  if (f.period_px < kMinPeriodPx)
    throw RigError("pattern_period",
                   "must be at least " + num(kMinPeriodPx) + " projector pixel, got " + num(f.period_px));
  const double edges = 2.0 * width / f.period_px;  // two per period, both pattern types alike
  if (edges > kMaxLightPlanes)
    throw RigError("pattern_period", "projector_width / pattern_period = " + num(width / f.period_px) +
                                         " fringes, more than the " + std::to_string(kMaxLightPlanes / 2) + " allowed");
  if (!std::isfinite(f.offset_px) || std::abs(f.offset_px) > kMaxOffsetPx)
    throw RigError("pattern_offset",
                   "must be finite and within +-" + num(kMaxOffsetPx) + " px, got " + num(f.offset_px));
  if (f.type == PatternType::Stripes && !(f.duty > 0 && f.duty < 1))
    throw RigError("pattern_duty", "must lie in (0, 1), got " + num(f.duty));
  if (f.type == PatternType::Sinusoid && (f.steps < kMinSteps || f.steps > kMaxSteps))
    throw RigError("pattern_steps", "phase shifting needs " + std::to_string(kMinSteps) + " to " +
                                        std::to_string(kMaxSteps) + " steps, got " + std::to_string(f.steps));
}

void checkCamera(const CameraModel& cam, const std::string& K_key, const std::string& D_key) {
  checkImageSize(cam.width(), cam.height());
  checkCameraMatrix(cam.K(), K_key);
  for (double d : cam.distortion())
    if (!std::isfinite(d)) throw RigError(D_key, "contains a non-finite value");
}

// Puts planes given without a projector model in the order in which they cross the working
// volume: by the x where each meets the horizontal line through the left optical axis at the
// planes' median depth on that axis. The matcher's binary search and the fringe order (index)
// rely on this order; a file may list the planes in any order.
void sortPlanes(std::vector<LightPlane>& planes) {
  std::vector<double> depths;
  for (const auto& p : planes) {
    const double t = p.intersect(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    if (std::isfinite(t) && t > 0) depths.push_back(t);
  }
  double z0 = 500.0;
  if (!depths.empty()) {
    std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
    z0 = depths[depths.size() / 2];
  }
  auto crossing = [z0](const LightPlane& p) {  // a x + c z0 + d = 0 at y = 0
    const Eigen::Vector4d& c = p.coefficients;
    if (std::abs(c.x()) < 1e-12) return std::numeric_limits<double>::infinity();  // rejected by the matcher
    return -(c.z() * z0 + c.w()) / c.x();
  };
  std::stable_sort(planes.begin(), planes.end(),
                   [&](const LightPlane& a, const LightPlane& b) { return crossing(a) < crossing(b); });
}

// Orients plane k so that plane k+1 (or, for the last, k-1) lies on the expected side, at the
// point where the neighbour crosses the left optical axis (the middle of the working volume).
void orientPlanes(std::vector<LightPlane>& planes) {
  const size_t K = planes.size();
  for (size_t k = 0; k < K; ++k) {
    Eigen::Vector4d& c = planes[k].coefficients;
    const double s = c.head<3>().norm();
    c /= s;
    planes[k].index = static_cast<int>(k);
  }
  if (K == 1) {
    if (planes[0].coefficients.x() < 0) planes[0].coefficients = -planes[0].coefficients;
    return;
  }
  const Eigen::Vector3d o = Eigen::Vector3d::Zero(), z = Eigen::Vector3d::UnitZ();
  for (size_t k = 0; k < K; ++k) {
    const size_t nb = k + 1 < K ? k + 1 : k - 1;
    const double want = k + 1 < K ? 1.0 : -1.0;
    double t = planes[nb].intersect(o, z);
    Eigen::Vector3d P = std::isfinite(t) && t > 0 ? Eigen::Vector3d(o + t * z) : Eigen::Vector3d(0, 0, 500);
    const double sd = planes[k].signedDistance(P);
    if (sd * want < 0) planes[k].coefficients = -planes[k].coefficients;
  }
}

}  // namespace

std::string referencePlaneProblem(const Eigen::Vector4d& plane) {
  if (!plane.allFinite()) return "contains a non-finite value";
  const double n = plane.head<3>().norm();
  if (!(n > 0) || !std::isfinite(n)) return "the normal (a, b, c) must be non-zero";
  const Eigen::Vector4d p = plane / n;
  if (std::abs(p[3]) > rig_limits::kMaxDistanceMm)
    return "lies " + num(std::abs(p[3])) + " mm from the camera, more than " + num(rig_limits::kMaxDistanceMm) + " mm";
  // The plane's point nearest to the camera centre is -d n; the scene lies at z > 0.
  const double z = -p[3] * p[2];
  if (!(z > 0))
    return z == 0 ? "is not in front of the cameras (it contains the camera or is parallel to its optical axis)"
                  : "lies behind the cameras (its point nearest to the camera has z = " + num(z) + " mm)";
  return "";
}

StereoMoireRig::StereoMoireRig(const CameraModel& left, const CameraModel& right,
                               const Eigen::Matrix3d& R, const Eigen::Vector3d& T) {
  setCameras(left, right, R, T);
}

void StereoMoireRig::setCameras(const CameraModel& left, const CameraModel& right,
                                const Eigen::Matrix3d& R, const Eigen::Vector3d& T) {
  left_ = left;
  right_ = right;
  R_ = R;
  T_ = T;
}

const ProjectorModel& StereoMoireRig::projector() const {
  if (!projector_) throw RigError("projector_matrix", "the rig has no pinhole projector model");
  return *projector_;
}

void StereoMoireRig::setProjector(const ProjectorModel& projector) {
  checkProjectorBounds(projector.width(), projector.height(), projector.pattern());
  projector_ = projector;
  planes_only_ = false;
  planes_ = projector.lightPlanes();
}

void StereoMoireRig::setLightPlanes(const std::vector<LightPlane>& planes) {
  if (planes.size() > static_cast<size_t>(rig_limits::kMaxLightPlanes))
    throw RigError("light_planes", std::to_string(planes.size()) + " planes, more than " +
                                       std::to_string(rig_limits::kMaxLightPlanes));
  projector_.reset();
  planes_only_ = true;
  planes_ = planes;
  for (auto& p : planes_) {
    p.column = std::numeric_limits<double>::quiet_NaN();
    const double n = p.coefficients.head<3>().norm();
    if (!(n > 0) || !p.coefficients.allFinite())
      throw RigError("light_planes", "plane " + std::to_string(&p - planes_.data()) + " is not a finite plane");
    p.coefficients /= n;
  }
  sortPlanes(planes_);
  if (!planes_.empty()) orientPlanes(planes_);
}

void StereoMoireRig::clearProjector() {
  projector_.reset();
  planes_only_ = false;
  planes_.clear();
}

void StereoMoireRig::setReferencePlane(const std::optional<Eigen::Vector4d>& plane) {
  if (!plane) {
    reference_plane_.reset();
    return;
  }
  const std::string problem = referencePlaneProblem(*plane);
  if (!problem.empty()) throw RigError("reference_plane", problem);
  Eigen::Vector4d p = *plane / plane->head<3>().norm();
  if (p[3] < 0) p = -p;  // normal towards the cameras: the origin has positive distance
  reference_plane_ = p;
}

Eigen::Matrix<double, 3, 4> StereoMoireRig::leftProjectionMatrix() const {
  Eigen::Matrix<double, 3, 4> M = Eigen::Matrix<double, 3, 4>::Zero();
  M.leftCols<3>() = left_.K();
  return M;
}

Eigen::Matrix<double, 3, 4> StereoMoireRig::rightProjectionMatrix() const {
  Eigen::Matrix<double, 3, 4> Rt;
  Rt.leftCols<3>() = R_;
  Rt.col(3) = T_;
  return right_.K() * Rt;
}

bool StereoMoireRig::isRowAligned(double tol) const {
  if (left_.hasDistortion() || right_.hasDistortion()) return false;
  if (std::abs(left_.skew()) > tol || std::abs(right_.skew()) > tol) return false;
  if ((R_ - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > tol) return false;
  const double b = std::abs(T_.x());
  if (std::abs(T_.y()) > tol * b || std::abs(T_.z()) > tol * b) return false;
  if (std::abs(left_.fy() - right_.fy()) > tol * left_.fy()) return false;
  if (std::abs(left_.fx() - right_.fx()) > tol * left_.fx()) return false;
  if (std::abs(left_.cy() - right_.cy()) > tol * left_.fy()) return false;
  return true;
}

void StereoMoireRig::validate() const {
  checkCamera(left_, "M1", "D1");
  checkCamera(right_, "M2", "D2");
  if (left_.imageSize() != right_.imageSize())
    throw RigError("image_width", "left and right cameras must have the same image size");
  checkRotation(R_, "R");
  if (!T_.allFinite()) throw RigError("T", "contains a non-finite value");
  if (!(T_.norm() > 1e-9)) throw RigError("T", "the baseline is zero");

  if (projector_) {
    const ProjectorModel& p = *projector_;
    checkCameraMatrix(p.K(), "projector_matrix");
    checkRotation(p.R(), "projector_R");
    if (!p.T().allFinite()) throw RigError("projector_T", "contains a non-finite value");
    checkProjectorBounds(p.width(), p.height(), p.pattern());
    const FringePattern& f = p.pattern();
    // The projector must face the scene in front of the cameras.
    const double axis_z = p.axis().z();
    // Probe the middle of the working volume: where the left optical axis meets the reference
    // plane, or 500 mm out when there is none.
    double probe_depth = 500.0;
    if (reference_plane_ && std::abs((*reference_plane_)[2]) > 1e-6) {
      const double t = -(*reference_plane_)[3] / (*reference_plane_)[2];
      if (t > 0) probe_depth = t;
    }
    const Eigen::Vector3d probe(0, 0, probe_depth);
    const double probe_z = (p.R() * probe + p.T()).z();
    if (!(axis_z > 0) || !(probe_z > 0)) {
      std::ostringstream s;
      s << "the projector is behind the cameras or faces away from the scene (optical axis z = "
        << axis_z << " in the left-camera frame)";
      throw RigError("projector_R", s.str());
    }
    if (f.type == PatternType::Stripes && planes_.empty())
      throw RigError("pattern_period", "no stripe edge falls inside the projector image");
  }
  if (planes_.size() > static_cast<size_t>(rig_limits::kMaxLightPlanes))
    throw RigError("light_planes", "more than " + std::to_string(rig_limits::kMaxLightPlanes) + " planes");
  for (const auto& pl : planes_) {
    if (!pl.coefficients.allFinite() || !(pl.coefficients.head<3>().norm() > 0))
      throw RigError("light_planes", "plane " + std::to_string(pl.index) + " is not a finite plane");
  }
  if (reference_plane_) {
    const std::string problem = referencePlaneProblem(*reference_plane_);
    if (!problem.empty()) throw RigError("reference_plane", problem);
  }
}

namespace {

// The rig in an open FileStorage, every number checked before anything is built from it.
StereoMoireRig readRig(const cv::FileStorage& fs) {
  StereoMoireRig rig;
  const cv::FileNode units = fs["units"];
  if (!units.empty()) {
    if (!units.isString() || static_cast<std::string>(units) != "mm")
      throw RigError("units", "only 'mm' is supported");
  }
  const int w = requiredInt(fs, "image_width");
  const int h = requiredInt(fs, "image_height");
  checkImageSize(w, h);
  const cv::Size size(w, h);
  const Eigen::Matrix3d K1 = toEigen3(required(fs, "M1", 3, 3));
  checkCameraMatrix(K1, "M1");
  const Eigen::Matrix3d K2 = toEigen3(required(fs, "M2", 3, 3));
  checkCameraMatrix(K2, "M2");
  const auto D1 = readDistortion(fs, "D1");
  const auto D2 = readDistortion(fs, "D2");
  const Eigen::Matrix3d R = toEigen3(required(fs, "R", 3, 3));
  const Eigen::Vector3d T = toEigenVec3(required(fs, "T", 3, 1));
  rig.setCameras(CameraModel(K1, D1, size), CameraModel(K2, D2, size), R, T);

  const bool has_pinhole = !fs["projector_matrix"].empty();
  const bool has_planes = !fs["light_planes"].empty();
  if (has_pinhole) {
    const Eigen::Matrix3d Kp = toEigen3(required(fs, "projector_matrix", 3, 3));
    checkCameraMatrix(Kp, "projector_matrix");
    const Eigen::Matrix3d Rp = toEigen3(required(fs, "projector_R", 3, 3));
    const Eigen::Vector3d Tp = toEigenVec3(required(fs, "projector_T", 3, 1));
    const int pw = requiredInt(fs, "projector_width");
    const int ph = requiredInt(fs, "projector_height");
    FringePattern pat;
    const cv::FileNode tnode = fs["pattern_type"];
    if (tnode.empty()) throw RigError("pattern_type", "missing");
    if (!tnode.isString()) throw RigError("pattern_type", "expected 'stripes' or 'sinusoid'");
    try {
      pat.type = patternTypeFromString(static_cast<std::string>(tnode));
    } catch (const ParameterError&) {
      throw RigError("pattern_type", "expected 'stripes' or 'sinusoid', got '" + static_cast<std::string>(tnode) + "'");
    }
    pat.period_px = requiredReal(fs, "pattern_period");
    pat.offset_px = fs["pattern_offset"].empty() ? 0.0 : requiredReal(fs, "pattern_offset");
    if (pat.type == PatternType::Stripes) pat.duty = requiredReal(fs, "pattern_duty");
    else pat.steps = requiredInt(fs, "pattern_steps");
    checkProjectorBounds(pw, ph, pat);  // before setProjector builds one light plane per edge
    checkRotation(Rp, "projector_R");
    rig.setProjector(ProjectorModel(Kp, Rp, Tp, pw, ph, pat));
  } else if (has_planes) {
    const cv::Mat P = readMatrix(fs["light_planes"], "light_planes");
    if (P.cols != 4 || P.rows < 1) throw RigError("light_planes", "expected a Kx4 matrix, got " + shape(P));
    if (P.rows > rig_limits::kMaxLightPlanes)
      throw RigError("light_planes",
                     std::to_string(P.rows) + " planes, more than " + std::to_string(rig_limits::kMaxLightPlanes));
    const cv::FileNode en = fs["light_plane_edges"];
    if (en.empty()) throw RigError("light_plane_edges", "missing (required with light_planes)");
    cv::Mat E = readMatrix(en, "light_plane_edges");
    if (E.total() != static_cast<size_t>(P.rows))
      throw RigError("light_plane_edges", "expected " + std::to_string(P.rows) + " entries (one per light plane), got " +
                                              std::to_string(E.total()));
    E = E.reshape(1, 1);
    std::vector<LightPlane> planes(P.rows);
    for (int k = 0; k < P.rows; ++k) {
      planes[k].coefficients = {P.at<double>(k, 0), P.at<double>(k, 1), P.at<double>(k, 2), P.at<double>(k, 3)};
      if (!(planes[k].coefficients.head<3>().norm() > 1e-12))
        throw RigError("light_planes", "plane " + std::to_string(k) + " has a zero normal");
      const double e = E.at<double>(0, k);
      if (e != 1.0 && e != -1.0) throw RigError("light_plane_edges", "entries must be +1 or -1");
      planes[k].edge = e > 0 ? EdgeType::Rising : EdgeType::Falling;
    }
    rig.setLightPlanes(planes);
  }
  if (!fs["reference_plane"].empty()) {
    cv::Mat rp = readMatrix(fs["reference_plane"], "reference_plane");
    if (rp.total() != 4) throw RigError("reference_plane", "expected 1x4 (a b c d), got " + shape(rp));
    rp = rp.reshape(1, 1);
    const Eigen::Vector4d p(rp.at<double>(0), rp.at<double>(1), rp.at<double>(2), rp.at<double>(3));
    const double n = p.head<3>().norm();
    if (std::abs(n - 1.0) > 1e-3)
      throw RigError("reference_plane", "the normal (a, b, c) must have unit length, got |n| = " + std::to_string(n));
    rig.setReferencePlane(p);
  }
  rig.validate();
  return rig;
}

}  // namespace

namespace {

// The structure of a YAML rig text, checked before OpenCV parses it. OpenCV 4.6's YAML parser
// loops forever when, after its first top-level collection, it meets a line that starts with '-'
// but is not "---" (fuzz/fuzz_rig_file found "%YAML:1.\n----u\ni\ni": "---" with a sequence on
// its own line, which ends at the next less indented line, where the parser skips three
// characters and then never moves past the '-'). A rig file is one map whose keys start in
// column 0 (what OpenCV writes, and docs/rig-file.md): then the first collection ends only at the
// end of the text, or at a "..." line after which nothing may follow, and the loop is never
// reached. So: directives ('%'), then at most one "---" alone on its line, then keys in column 0
// with their values on the same or more indented lines, and after a "..." only blank lines and
// comments. XML and JSON (first character '<' or '{') go to OpenCV unchecked: their parsers are
// not the YAML one. Throws IoError naming the line.
void checkYamlRigStructure(const std::string& text, const std::string& what) {
  std::size_t begin = 0;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) begin = 3;  // UTF-8 byte order mark
  const std::size_t first = text.find_first_not_of(" \t\r\n", begin);
  if (first != std::string::npos && (text[first] == '<' || text[first] == '{')) return;
  enum class Part { Head, Document, Content, End } part = Part::Head;
  int line_no = 0;
  for (std::size_t pos = begin; pos < text.size();) {
    const std::size_t eol = std::min(text.find('\n', pos), text.size());
    ++line_no;
    const std::string_view line(text.data() + pos, eol - pos);
    pos = eol + 1;
    const std::size_t lead = line.find_first_not_of(' ');
    if (lead == std::string_view::npos || line[lead] == '#' || line[lead] == '\r') continue;  // blank, comment
    const auto fail = [&](const std::string& why) {
      throw IoError("cannot parse " + what + ": line " + std::to_string(line_no) + ": " + why +
                    " (a rig file is one map of keys starting in column 0; docs/rig-file.md)");
    };
    const bool marker_alone = [&] {  // "---" or "..." with nothing after it but spaces or a comment
      const std::size_t rest = line.find_first_not_of(" \r", 3);
      return rest == std::string_view::npos || line[rest] == '#';
    }();
    if (part == Part::End) fail("nothing may follow the document's end marker \"...\"");
    if (lead == 0 && line[0] == '%') {
      if (part != Part::Head) fail("a directive ('%') after the document began");
      continue;
    }
    if (lead == 0 && line.substr(0, 3) == "---") {
      if (part == Part::Content) fail("a second document (\"---\"): a rig file is one");
      if (part == Part::Document) fail("a second \"---\"");
      if (!marker_alone) fail("\"---\" must stand alone on its line");
      part = Part::Document;
      continue;
    }
    if (lead == 0 && line.substr(0, 3) == "...") {
      if (!marker_alone) fail("\"...\" must stand alone on its line");
      part = Part::End;
      continue;
    }
    if (part != Part::Content) {  // the first line of the map
      if (lead != 0) fail("the first key must start in column 0");
      part = Part::Content;
    }
    if (lead == 0 && !(std::isalnum(static_cast<unsigned char>(line[0])) || line[0] == '_'))
      fail(std::string("a line in column 0 must start with a key, not '") + line[0] + "'");
  }
}

// The whole rig file, for the structure check; IoError when it cannot be read or is larger than
// any rig file (rig_limits::kMaxRigFileBytes).
std::string readRigText(const std::string& path, const std::string& what) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw IoError("cannot open " + what);
  const std::streamoff size = f.tellg();
  if (size < 0) throw IoError("cannot read " + what);
  if (size > rig_limits::kMaxRigFileBytes)
    throw IoError(what + " is " + std::to_string(size) + " bytes, more than the " +
                  std::to_string(rig_limits::kMaxRigFileBytes) + " a rig file may hold");
  std::string text(static_cast<std::size_t>(size), '\0');
  f.seekg(0);
  if (!f.read(text.data(), size)) throw IoError("cannot read " + what);
  return text;
}

// Opens `fs` with `open` and reads the rig, `what` naming the source in the messages. OpenCV's
// parser throws more than cv::Exception: "%YAML:1.\n o:3\n :" makes FileStorage::open throw
// std::length_error (found by fuzz/fuzz_rig_file). Whatever is not the library's own error
// becomes an IoError, as the reader promises.
template <typename Open>
StereoMoireRig parseRig(const std::string& what, Open open) {
  cv::FileStorage fs;
  try {
    if (!open(fs)) throw IoError("cannot open " + what);
    return readRig(fs);
  } catch (const Error&) {
    throw;
  } catch (const cv::Exception& e) {
    throw IoError("cannot parse " + what + ": " + e.msg);
  } catch (const std::exception& e) {
    throw IoError("cannot parse " + what + ": " + e.what());
  }
}

}  // namespace

namespace {

// A rig file's content, `what` naming it: read from memory, so that the file is read once, after
// its structure was checked.
StereoMoireRig parseRigText(const std::string& text, const std::string& what) {
  // Said plainly, rather than what FileStorage makes of them.
  if (text.empty()) throw IoError("cannot parse " + what + ": it is empty");
  if (text.size() >= 2 && text[0] == '\x1f' && text[1] == '\x8b')
    throw IoError("cannot parse " + what + ": it is gzip-compressed; decompress it first (gunzip)");
  checkYamlRigStructure(text, what);
  return parseRig(what, [&](cv::FileStorage& fs) {
    return fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  });
}

}  // namespace

StereoMoireRig StereoMoireRig::load(const std::string& path) {
  const std::string what = "rig file '" + path + "'";
  return parseRigText(readRigText(path, what), what);
}

StereoMoireRig StereoMoireRig::loadFromString(const std::string& text) { return parseRigText(text, "rig text"); }

void StereoMoireRig::save(const std::string& path) const {
  // Composed in memory, then written in one go: no partial rig file on any failure.
  std::string text;
  try {
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs << "units" << "mm";
    fs << "image_width" << left_.width() << "image_height" << left_.height();
    fs << "M1" << toCv(left_.K());
    fs << "D1" << (left_.distortion().empty() ? cv::Mat::zeros(1, 5, CV_64F) : left_.cvDistortion());
    fs << "M2" << toCv(right_.K());
    fs << "D2" << (right_.distortion().empty() ? cv::Mat::zeros(1, 5, CV_64F) : right_.cvDistortion());
    fs << "R" << toCv(R_) << "T" << toCv(T_);
    if (projector_) {
      const ProjectorModel& p = *projector_;
      fs << "projector_matrix" << toCv(p.K()) << "projector_R" << toCv(p.R()) << "projector_T" << toCv(p.T());
      fs << "projector_width" << p.width() << "projector_height" << p.height();
      fs << "pattern_type" << toString(p.pattern().type);
      fs << "pattern_period" << p.pattern().period_px;
      fs << "pattern_duty" << p.pattern().duty;
      fs << "pattern_offset" << p.pattern().offset_px;
      fs << "pattern_steps" << p.pattern().steps;
    } else if (planes_only_ && !planes_.empty()) {
      cv::Mat P(static_cast<int>(planes_.size()), 4, CV_64F), E(1, static_cast<int>(planes_.size()), CV_64F);
      for (size_t k = 0; k < planes_.size(); ++k) {
        for (int c = 0; c < 4; ++c) P.at<double>(static_cast<int>(k), c) = planes_[k].coefficients[c];
        E.at<double>(0, static_cast<int>(k)) = planes_[k].edge == EdgeType::Rising ? 1.0 : -1.0;
      }
      fs << "light_planes" << P << "light_plane_edges" << E;
    }
    if (reference_plane_) fs << "reference_plane" << toCv(reference_plane_->transpose());
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    throw IoError("cannot write rig file '" + path + "': " + e.msg);
  }
  writeTextFileAtomic(path, text);
}

}  // namespace moire_pcl
