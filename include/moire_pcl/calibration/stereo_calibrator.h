#pragma once
/// \file Stereo camera calibration from chessboard images (Zhang's method, as the seed does it):
/// corner detection with sub-pixel refinement, calibrateCamera per camera, then stereoCalibrate.
/// The result is a cameras-only rig in the conventions of CONVENTIONS.md (left camera = world,
/// X_right = R X_left + T, mm), with a report of every view: its reprojection errors, or why it
/// was left out.
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <opencv2/core.hpp>

#include <limits>
#include <string>
#include <vector>

namespace moire_pcl {

/// Finds a chessboard's inner corners in one image.
class ChessboardDetector {
 public:
  struct Params {
    cv::Size board_size{9, 6};  ///< inner corners per row x per column (OpenCV's pattern size)
    /// findChessboardCornersSB (sector based, sub-pixel by itself) instead of
    /// findChessboardCorners + cornerSubPix.
    bool sector_based = false;
    /// cornerSubPix half window, at most; it is shrunk to 40 % of the smallest corner spacing
    /// found in the image so that the window never reaches the neighbouring corners.
    int max_subpix_half_window_px = 11;
    int subpix_iterations = 100;
    double subpix_epsilon_px = 1e-4;
  };

  ChessboardDetector() = default;
  explicit ChessboardDetector(const Params& params);
  const Params& params() const { return params_; }

  /// True when the whole board is found; `corners` then holds board_size.area() points in
  /// OpenCV's order (row by row). 8- or 16-bit, gray or colour.
  bool detect(const cv::Mat& image, std::vector<cv::Point2f>& corners) const;

 private:
  Params params_;
};

/// One stereo view (an image pair) of a calibration.
struct CalibrationView {
  std::string left_name, right_name;
  bool found_left = false, found_right = false;
  bool used = false;            ///< went into the final calibration
  std::string rejected_reason;  ///< why not (empty when used)
  std::vector<cv::Point2f> corners_left, corners_right;
  /// RMS reprojection error of this view's corners, px (NaN for views not used).
  double rms_left_px = std::numeric_limits<double>::quiet_NaN();
  double rms_right_px = std::numeric_limits<double>::quiet_NaN();
  double rms_stereo_px = std::numeric_limits<double>::quiet_NaN();  ///< both cameras, final rig
};

struct StereoCalibrationResult {
  StereoMoireRig rig;  ///< cameras only
  std::vector<CalibrationView> views;
  size_t used_views = 0;
  double rms_left_px = 0, rms_right_px = 0;  ///< calibrateCamera, per camera
  double rms_stereo_px = 0;                  ///< stereoCalibrate, both cameras
  double baseline_mm = 0;                    ///< |T|
  double rotation_deg = 0;                   ///< angle of R
  /// After rectification of the final rig: mean |y_left - y_right| of corresponding corners, px
  /// (the epipolar error; what a row-based reconstruction sees).
  double mean_rectified_row_error_px = 0;
  /// Human-readable report: one line per view, then the totals.
  std::string report() const;
};

/// Zhang calibration of a stereo pair from chessboard views.
class StereoCalibrator {
 public:
  struct Params {
    ChessboardDetector::Params board;
    double square_mm = 25.0;  ///< side of one square
    int min_views = 3;        ///< usable pairs needed (OpenCV needs at least 3 for a full model)
    /// Distortion model: 0 (none), 2 (k1 k2), 4 (k1 k2 p1 p2: k3 fixed at 0, as OpenCV's
    /// stereo_calib does and recommends for ordinary lenses), 5 (k1 k2 p1 p2 k3, calibrateCamera's
    /// default; k3 is easily overfitted where no corner was seen, e.g. the image corners) or 8
    /// (rational, for wide-angle lenses). On the virtual rig (no distortion) 5 coefficients
    /// lose 3-10 % of the reconstructed edges at the image borders; 4 lose none.
    int distortion_coefficients = 4;
    bool fix_aspect_ratio = false;     ///< fx = fy
    bool zero_tangent_distortion = false;
    /// Refine both cameras' intrinsics together with R, T in stereoCalibrate (uses the stereo
    /// constraint; otherwise the per-camera intrinsics are kept fixed).
    bool refine_intrinsics = true;
    /// A view is rejected (and the calibration redone without it) when its RMS error exceeds
    /// both outlier_min_px and outlier_factor times the median view RMS.
    double outlier_factor = 5.0;
    double outlier_min_px = 2.0;
    int max_iterations = 100;
  };

  StereoCalibrator();
  explicit StereoCalibrator(const Params& params);
  const Params& params() const { return params_; }

  /// Calibrates from image pairs (left[i], right[i]); names are used in the report.
  /// Throws CalibrationError when left and right counts differ, when no board is found in any
  /// pair, or when fewer than min_views pairs are usable; ImageError for empty images.
  StereoCalibrationResult calibrate(const std::vector<cv::Mat>& left, const std::vector<cv::Mat>& right,
                                    const std::vector<std::string>& left_names = {},
                                    const std::vector<std::string>& right_names = {}) const;
  /// Same from image files (read with readGrayImage: ImageError names an unreadable file).
  StereoCalibrationResult calibrateFiles(const std::vector<std::string>& left,
                                         const std::vector<std::string>& right) const;

 private:
  Params params_;
};

/// Files matching a glob pattern (cv::glob, sorted). Throws IoError when nothing matches.
std::vector<std::string> globFiles(const std::string& pattern);

/// Parses "9x6" (also "9X6", "9,6") into a size; throws ParameterError.
cv::Size parseSize(const std::string& text, const std::string& what);

/// Reads the output of OpenCV's stereo_calib sample: `intrinsics` holds M1 D1 M2 D2,
/// `extrinsics` holds R T (R1 R2 P1 P2 Q are ignored; one file holding all six keys may be given
/// twice). stereo_calib writes T in units of its square size: `t_scale` converts T to mm (e.g. 25
/// for a run with square size 1 on a 25 mm board). stereo_calib stores no image size, hence
/// `image_size`. Throws RigError naming the key on a missing or malformed entry, IoError when a
/// file cannot be read.
StereoMoireRig importOpenCvStereoCalibration(const std::string& intrinsics, const std::string& extrinsics,
                                             cv::Size image_size, double t_scale = 1.0);

/// A corner preview of one view: left | right with the detected corners drawn (8-bit BGR) and a
/// caption (used / rejected and why).
cv::Mat drawCalibrationView(const cv::Mat& left, const cv::Mat& right, const CalibrationView& view,
                            cv::Size board_size);

}  // namespace moire_pcl
