#include "moire_pcl/calibration/stereo_calibrator.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/io/image_io.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace moire_pcl {

namespace {

cv::Mat toGray8(const cv::Mat& in) {
  cv::Mat g = in;
  if (g.channels() == 3) cv::cvtColor(g, g, cv::COLOR_BGR2GRAY);
  else if (g.channels() == 4) cv::cvtColor(g, g, cv::COLOR_BGRA2GRAY);
  if (g.depth() == CV_16U) g.convertTo(g, CV_8U, 1.0 / 257.0);
  else if (g.depth() != CV_8U) g.convertTo(g, CV_8U);
  return g;
}

std::string sizeText(cv::Size s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

Eigen::Matrix3d toEigen(const cv::Mat& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m.at<double>(r, c);
  return e;
}

std::vector<double> toVector(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  d = d.reshape(1, 1);
  std::vector<double> v(d.begin<double>(), d.end<double>());
  bool any = false;
  for (double x : v) any = any || x != 0.0;
  return any ? v : std::vector<double>{};
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

// ---------------------------------------------------------------------------------------------
ChessboardDetector::ChessboardDetector(const Params& p) : params_(p) {
  if (p.board_size.width < 2 || p.board_size.height < 2)
    throw ParameterError("chessboard: at least 2x2 inner corners, got " + sizeText(p.board_size));
  if (p.max_subpix_half_window_px < 1) throw ParameterError("chessboard: max_subpix_half_window_px must be >= 1");
}

bool ChessboardDetector::detect(const cv::Mat& image, std::vector<cv::Point2f>& corners) const {
  corners.clear();
  if (image.empty()) throw ImageError("chessboard detection: empty image");
  const cv::Mat g = toGray8(image);
  const cv::Size bs = params_.board_size;
  bool found;
  if (params_.sector_based) {
    found = cv::findChessboardCornersSB(g, bs, corners,
                                        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  } else {
    found = cv::findChessboardCorners(g, bs, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (found) {
      // Smallest distance between neighbouring corners bounds the refinement window.
      double spacing = 1e9;
      for (int r = 0; r < bs.height; ++r)
        for (int c = 0; c < bs.width; ++c) {
          const cv::Point2f p = corners[r * bs.width + c];
          if (c + 1 < bs.width) spacing = std::min(spacing, double(cv::norm(p - corners[r * bs.width + c + 1])));
          if (r + 1 < bs.height) spacing = std::min(spacing, double(cv::norm(p - corners[(r + 1) * bs.width + c])));
        }
      const int half = std::max(2, std::min(params_.max_subpix_half_window_px, static_cast<int>(0.4 * spacing)));
      cv::cornerSubPix(g, corners, cv::Size(half, half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, params_.subpix_iterations,
                                        params_.subpix_epsilon_px));
    }
  }
  if (!found || static_cast<int>(corners.size()) != bs.area()) {
    corners.clear();
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
std::string StereoCalibrationResult::report() const {
  std::ostringstream s;
  char buf[512];
  for (size_t i = 0; i < views.size(); ++i) {
    const CalibrationView& v = views[i];
    std::snprintf(buf, sizeof buf, "view %2zu  %s | %s  ", i + 1, v.left_name.c_str(), v.right_name.c_str());
    s << buf;
    if (v.used) {
      std::snprintf(buf, sizeof buf, "used      reprojection RMS left %.3f px, right %.3f px, stereo %.3f px\n",
                    v.rms_left_px, v.rms_right_px, v.rms_stereo_px);
      s << buf;
    } else {
      s << "rejected: " << v.rejected_reason << "\n";
    }
  }
  std::snprintf(buf, sizeof buf,
                "used %zu of %zu views; reprojection RMS: left %.3f px, right %.3f px (calibrateCamera), "
                "stereo %.3f px (stereoCalibrate)\n",
                used_views, views.size(), rms_left_px, rms_right_px, rms_stereo_px);
  s << buf;
  for (int c = 0; c < 2; ++c) {
    const CameraModel& m = c == 0 ? rig.left() : rig.right();
    std::snprintf(buf, sizeof buf, "%s camera: fx %.3f  fy %.3f  cx %.3f  cy %.3f  distortion [", c == 0 ? "left " : "right",
                  m.fx(), m.fy(), m.cx(), m.cy());
    s << buf;
    for (size_t k = 0; k < m.distortion().size(); ++k) s << (k ? " " : "") << m.distortion()[k];
    s << "]\n";
  }
  std::snprintf(buf, sizeof buf,
                "baseline |T| = %.4f mm, T = (%.4f, %.4f, %.4f) mm, rotation %.4f deg; rectified row error %.3f px "
                "(mean |y_L - y_R| of the corners)\n",
                baseline_mm, rig.T().x(), rig.T().y(), rig.T().z(), rotation_deg, mean_rectified_row_error_px);
  s << buf;
  return s.str();
}

// ---------------------------------------------------------------------------------------------
StereoCalibrator::StereoCalibrator() : StereoCalibrator(Params()) {}

StereoCalibrator::StereoCalibrator(const Params& p) : params_(p) {
  ChessboardDetector check(p.board);
  (void)check;
  if (!(p.square_mm > 0)) throw ParameterError("square size must be positive, got " + std::to_string(p.square_mm));
  if (p.min_views < 3) throw ParameterError("min_views must be at least 3");
  if (p.distortion_coefficients != 0 && p.distortion_coefficients != 2 && p.distortion_coefficients != 4 &&
      p.distortion_coefficients != 5 && p.distortion_coefficients != 8)
    throw ParameterError("distortion_coefficients must be 0, 2, 4, 5 or 8");
  if (!(p.outlier_factor > 1) || p.outlier_min_px < 0) throw ParameterError("outlier_factor > 1, outlier_min_px >= 0");
  if (p.max_iterations < 1) throw ParameterError("max_iterations must be positive");
}

StereoCalibrationResult StereoCalibrator::calibrateFiles(const std::vector<std::string>& left,
                                                         const std::vector<std::string>& right) const {
  if (left.size() != right.size())
    throw CalibrationError("got " + std::to_string(left.size()) + " left and " + std::to_string(right.size()) +
                           " right images; the views are pairs, so the counts must be equal");
  std::vector<cv::Mat> L, R;
  for (const auto& f : left) L.push_back(readGrayImage(f));
  for (const auto& f : right) R.push_back(readGrayImage(f));
  return calibrate(L, R, left, right);
}

StereoCalibrationResult StereoCalibrator::calibrate(const std::vector<cv::Mat>& left, const std::vector<cv::Mat>& right,
                                                    const std::vector<std::string>& left_names,
                                                    const std::vector<std::string>& right_names) const {
  const Params& P = params_;
  if (left.size() != right.size())
    throw CalibrationError("got " + std::to_string(left.size()) + " left and " + std::to_string(right.size()) +
                           " right images; the views are pairs, so the counts must be equal");
  if (left.empty()) throw CalibrationError("no calibration images");
  const size_t N = left.size();
  StereoCalibrationResult res;
  res.views.resize(N);
  for (size_t i = 0; i < N; ++i) {
    res.views[i].left_name = i < left_names.size() ? left_names[i] : "left[" + std::to_string(i) + "]";
    res.views[i].right_name = i < right_names.size() ? right_names[i] : "right[" + std::to_string(i) + "]";
    if (left[i].empty()) throw ImageError("calibration image '" + res.views[i].left_name + "' is empty");
    if (right[i].empty()) throw ImageError("calibration image '" + res.views[i].right_name + "' is empty");
  }
  const cv::Size size = left[0].size();

  // Corners in every image (the slow part; images are independent).
  const ChessboardDetector det(P.board);
  cv::parallel_for_(cv::Range(0, static_cast<int>(2 * N)), [&](const cv::Range& r) {
    for (int k = r.start; k < r.end; ++k) {
      CalibrationView& v = res.views[k / 2];
      if (k % 2 == 0) v.found_left = det.detect(left[k / 2], v.corners_left);
      else v.found_right = det.detect(right[k / 2], v.corners_right);
    }
  });
  size_t any_found = 0;
  for (size_t i = 0; i < N; ++i) {
    CalibrationView& v = res.views[i];
    any_found += v.found_left || v.found_right;
    if (left[i].size() != size || right[i].size() != size) {
      v.rejected_reason = "image size " + sizeText(left[i].size()) + " / " + sizeText(right[i].size()) +
                          " differs from the first view's " + sizeText(size);
    } else if (!v.found_left && !v.found_right) {
      v.rejected_reason = "board not found in either image";
    } else if (!v.found_left) {
      v.rejected_reason = "board not found in the left image";
    } else if (!v.found_right) {
      v.rejected_reason = "board not found in the right image";
    } else if (v.corners_left.size() != v.corners_right.size()) {
      v.rejected_reason = "corner counts differ (" + std::to_string(v.corners_left.size()) + " left, " +
                          std::to_string(v.corners_right.size()) + " right)";
    } else {
      v.used = true;
      // The detector may start a board at either end; the pair must agree (cameras side by
      // side see the board the same way up).
      const cv::Point2f dl = v.corners_left.back() - v.corners_left.front();
      const cv::Point2f dr = v.corners_right.back() - v.corners_right.front();
      if (dl.dot(dr) < 0) std::reverse(v.corners_right.begin(), v.corners_right.end());
    }
  }
  const std::string board = sizeText(P.board.board_size);
  if (any_found == 0)
    throw CalibrationError("no " + board + " chessboard found in any of the " + std::to_string(N) +
                           " image pairs (check --board: it counts inner corners, e.g. 9x6 for a board of 10x7 squares)");

  std::vector<cv::Point3f> obj;
  for (int j = 0; j < P.board.board_size.height; ++j)
    for (int i = 0; i < P.board.board_size.width; ++i)
      obj.emplace_back(static_cast<float>(i * P.square_mm), static_cast<float>(j * P.square_mm), 0.0f);

  int flags = 0;
  if (P.distortion_coefficients == 0)
    flags |= cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
  if (P.distortion_coefficients == 2) flags |= cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
  if (P.distortion_coefficients == 4) flags |= cv::CALIB_FIX_K3;
  if (P.distortion_coefficients == 8) flags |= cv::CALIB_RATIONAL_MODEL;
  if (P.zero_tangent_distortion) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (P.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  const cv::TermCriteria crit(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, P.max_iterations, 1e-12);

  auto requireViews = [&](const std::string& why) {
    size_t used = 0;
    for (const auto& v : res.views) used += v.used;
    if (static_cast<int>(used) >= P.min_views) return;
    std::ostringstream s;
    s << "only " << used << " usable view" << (used == 1 ? "" : "s") << why << "; at least " << P.min_views
      << " are needed. Rejected:";
    for (const auto& v : res.views)
      if (!v.used) s << "\n  " << v.left_name << " | " << v.right_name << ": " << v.rejected_reason;
    throw CalibrationError(s.str());
  };
  requireViews(" (board found in both images of a pair)");

  cv::Mat K1, D1, K2, D2;
  std::vector<size_t> idx;
  for (int round = 0;; ++round) {
    idx.clear();
    std::vector<std::vector<cv::Point3f>> O;
    std::vector<std::vector<cv::Point2f>> IL, IR;
    for (size_t i = 0; i < N; ++i)
      if (res.views[i].used) {
        idx.push_back(i);
        O.push_back(obj);
        IL.push_back(res.views[i].corners_left);
        IR.push_back(res.views[i].corners_right);
      }
    K1 = cv::Mat(), D1 = cv::Mat(), K2 = cv::Mat(), D2 = cv::Mat();
    std::vector<cv::Mat> rv, tv;
    cv::Mat sdi, sde, errL, errR;
    if (P.fix_aspect_ratio) {
      K1 = cv::Mat::eye(3, 3, CV_64F);
      K2 = cv::Mat::eye(3, 3, CV_64F);
    }
    try {
      res.rms_left_px = cv::calibrateCamera(O, IL, size, K1, D1, rv, tv, sdi, sde, errL, flags, crit);
      res.rms_right_px = cv::calibrateCamera(O, IR, size, K2, D2, rv, tv, sdi, sde, errR, flags, crit);
    } catch (const cv::Exception& e) {
      throw CalibrationError("calibrateCamera failed: " + e.msg);
    }
    std::vector<double> worst;
    for (size_t k = 0; k < idx.size(); ++k) {
      res.views[idx[k]].rms_left_px = errL.at<double>(static_cast<int>(k));
      res.views[idx[k]].rms_right_px = errR.at<double>(static_cast<int>(k));
      worst.push_back(std::max(errL.at<double>(static_cast<int>(k)), errR.at<double>(static_cast<int>(k))));
    }
    const double limit = std::max(P.outlier_min_px, P.outlier_factor * median(worst));
    bool rejected = false;
    for (size_t k = 0; k < idx.size(); ++k)
      if (worst[k] > limit && round < 3) {
        CalibrationView& v = res.views[idx[k]];
        char buf[160];
        std::snprintf(buf, sizeof buf, "reprojection error %.2f px (left %.2f, right %.2f) exceeds %.2f px", worst[k],
                      v.rms_left_px, v.rms_right_px, limit);
        v.used = false;
        v.rejected_reason = buf;
        v.rms_left_px = v.rms_right_px = std::numeric_limits<double>::quiet_NaN();
        rejected = true;
      }
    if (!rejected) break;
    requireViews(" after rejecting outlier views");
  }

  // Stereo.
  std::vector<std::vector<cv::Point3f>> O(idx.size(), obj);
  std::vector<std::vector<cv::Point2f>> IL, IR;
  for (size_t i : idx) {
    IL.push_back(res.views[i].corners_left);
    IR.push_back(res.views[i].corners_right);
  }
  cv::Mat R, T, E, F, errS;
  int sflags = flags | (P.refine_intrinsics ? cv::CALIB_USE_INTRINSIC_GUESS : cv::CALIB_FIX_INTRINSIC);
  try {
    res.rms_stereo_px = cv::stereoCalibrate(O, IL, IR, K1, D1, K2, D2, size, R, T, E, F, errS, sflags, crit);
  } catch (const cv::Exception& e) {
    throw CalibrationError("stereoCalibrate failed: " + e.msg);
  }
  for (size_t k = 0; k < idx.size(); ++k) {
    const double el = errS.at<double>(static_cast<int>(k), 0), er = errS.at<double>(static_cast<int>(k), 1);
    res.views[idx[k]].rms_stereo_px = std::sqrt(0.5 * (el * el + er * er));
  }
  res.used_views = idx.size();
  R.convertTo(R, CV_64F);
  T.convertTo(T, CV_64F);
  const Eigen::Vector3d Te(T.at<double>(0), T.at<double>(1), T.at<double>(2));
  const Eigen::Matrix3d Re = toEigen(R);
  res.rig = StereoMoireRig(CameraModel(toEigen(K1), toVector(D1), size), CameraModel(toEigen(K2), toVector(D2), size),
                           Re, Te);
  res.rig.validate();
  res.baseline_mm = Te.norm();
  res.rotation_deg = Eigen::AngleAxisd(Re).angle() * 180.0 / M_PI;

  // Epipolar check on the rectified images (what the row-based reconstruction relies on).
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K1, D1, K2, D2, size, R, T, R1, R2, P1, P2, Q, 0, -1, size);
  double sum = 0;
  size_t n = 0;
  for (size_t k = 0; k < idx.size(); ++k) {
    std::vector<cv::Point2f> ul, ur;
    cv::undistortPoints(IL[k], ul, K1, D1, R1, P1);
    cv::undistortPoints(IR[k], ur, K2, D2, R2, P2);
    for (size_t j = 0; j < ul.size(); ++j, ++n) sum += std::abs(ul[j].y - ur[j].y);
  }
  res.mean_rectified_row_error_px = n ? sum / n : 0.0;
  return res;
}

// ---------------------------------------------------------------------------------------------
std::vector<std::string> globFiles(const std::string& pattern) {
  std::vector<cv::String> found;
  try {
    cv::glob(pattern, found, false);
  } catch (const cv::Exception& e) {
    throw IoError("cannot list '" + pattern + "': " + e.msg);
  }
  if (found.empty()) throw IoError("no file matches '" + pattern + "'");
  std::vector<std::string> out(found.begin(), found.end());
  std::sort(out.begin(), out.end());
  return out;
}

cv::Size parseSize(const std::string& text, const std::string& what) {
  int w = 0, h = 0;
  char sep = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &sep, &h, &extra) != 3 || (sep != 'x' && sep != 'X' && sep != ',') ||
      w <= 0 || h <= 0)
    throw ParameterError(what + " must look like 9x6 (two positive integers), got '" + text + "'");
  return {w, h};
}

namespace {
cv::Mat readKey(const cv::FileStorage& fs, const std::string& file, const std::string& key, int rows, int cols) {
  const cv::FileNode n = fs[key];
  if (n.empty()) throw RigError(key, "missing in '" + file + "'");
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception&) {
    throw RigError(key, "expected an opencv-matrix in '" + file + "'");
  }
  if (m.empty() || m.channels() != 1) throw RigError(key, "expected an opencv-matrix in '" + file + "'");
  m.convertTo(m, CV_64F);
  if (cols == 1 && (m.rows == 1 || m.cols == 1) && static_cast<int>(m.total()) == rows) m = m.reshape(1, rows);
  if (rows > 0 && (m.rows != rows || m.cols != cols))
    throw RigError(key, "expected " + std::to_string(rows) + "x" + std::to_string(cols) + " in '" + file + "', got " +
                            std::to_string(m.rows) + "x" + std::to_string(m.cols));
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c)
      if (!std::isfinite(m.at<double>(r, c))) throw RigError(key, "contains a non-finite value in '" + file + "'");
  return m;
}

cv::FileStorage openYaml(const std::string& path) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) throw IoError("cannot open '" + path + "'");
  } catch (const cv::Exception& e) {
    throw IoError("cannot parse '" + path + "': " + e.msg);
  }
  return fs;
}
}  // namespace

StereoMoireRig importOpenCvStereoCalibration(const std::string& intrinsics, const std::string& extrinsics,
                                             cv::Size image_size, double t_scale) {
  if (image_size.width <= 0 || image_size.height <= 0)
    throw ParameterError("the image size is needed (stereo_calib does not store it)");
  if (!(t_scale > 0) || !std::isfinite(t_scale)) throw ParameterError("T scale must be positive");
  cv::FileStorage fi = openYaml(intrinsics);
  cv::FileStorage fe = openYaml(extrinsics);
  const cv::Mat M1 = readKey(fi, intrinsics, "M1", 3, 3), M2 = readKey(fi, intrinsics, "M2", 3, 3);
  const cv::Mat D1 = readKey(fi, intrinsics, "D1", -1, -1), D2 = readKey(fi, intrinsics, "D2", -1, -1);
  cv::Mat R = readKey(fe, extrinsics, "R", -1, -1);
  if (R.total() == 3) cv::Rodrigues(R.reshape(1, 3), R);  // a rotation vector
  if (R.rows != 3 || R.cols != 3) throw RigError("R", "expected 3x3 (or a rotation vector) in '" + extrinsics + "'");
  const cv::Mat T = readKey(fe, extrinsics, "T", 3, 1);
  for (const auto& [m, key] : {std::pair{&D1, "D1"}, std::pair{&D2, "D2"}}) {
    const size_t c = m->total();
    if ((m->rows != 1 && m->cols != 1) || (c != 4 && c != 5 && c != 8 && c != 12 && c != 14))
      throw RigError(key, "expected 4, 5, 8, 12 or 14 distortion coefficients in '" + intrinsics + "'");
  }
  const Eigen::Vector3d Te = t_scale * Eigen::Vector3d(T.at<double>(0), T.at<double>(1), T.at<double>(2));
  StereoMoireRig rig(CameraModel(toEigen(M1), toVector(D1), image_size), CameraModel(toEigen(M2), toVector(D2), image_size),
                     toEigen(R), Te);
  rig.validate();
  return rig;
}

cv::Mat drawCalibrationView(const cv::Mat& left, const cv::Mat& right, const CalibrationView& v, cv::Size board) {
  cv::Mat panels[2];
  const cv::Mat* src[2] = {&left, &right};
  const std::vector<cv::Point2f>* corners[2] = {&v.corners_left, &v.corners_right};
  const bool found[2] = {v.found_left, v.found_right};
  for (int c = 0; c < 2; ++c) {
    cv::cvtColor(toGray8(*src[c]), panels[c], cv::COLOR_GRAY2BGR);
    if (!corners[c]->empty()) cv::drawChessboardCorners(panels[c], board, *corners[c], found[c]);
  }
  if (panels[1].rows != panels[0].rows) cv::resize(panels[1], panels[1], panels[0].size());
  cv::Mat out;
  cv::hconcat(panels[0], panels[1], out);
  char buf[200];
  if (v.used) std::snprintf(buf, sizeof buf, "used: RMS %.3f / %.3f px", v.rms_left_px, v.rms_right_px);
  else std::snprintf(buf, sizeof buf, "rejected: %s", v.rejected_reason.c_str());
  cv::putText(out, buf, cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX, 0.7, v.used ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255),
              2);
  return out;
}

}  // namespace moire_pcl
