#pragma once
/// \file Rectification of an uncalibrated stereo pair from structured-light code matches.
///
/// A temporal code (a Gray code of the projector's columns and one of its rows) gives every lit
/// pixel of each view the projector (column, row) it sees; pixels of the two views with the same
/// code see the same scene point. Those matches fix the epipolar geometry (fundamental matrix,
/// RANSAC) and, through it, a pair of rectifying homographies (Hartley's method,
/// cv::stereoRectifyUncalibrated), with no calibration board and no intrinsics. The rectified
/// pair is what the cameras-only reconstruction expects: rows aligned, disparity x_L - x_R > 0.
///
///   const CodeCorrespondences m = matchCodeCentroids(col_l, row_l, col_r, row_r);
///   const UncalibratedRectification rect = UncalibratedRectification::compute(m, size);
///   cv::Mat left = rect.warpLeft(raw_left), right = rect.warpRight(raw_right);
///
/// The rectified pair has no metric scale: depth from it needs a nominal focal length and
/// baseline (dataset_layout.h gives them), and holds only up to the homographies' projective
/// distortion. Disparities, and their comparison with a reference decoded in the same frame, are
/// exact.
#include <opencv2/core.hpp>

#include <cstddef>
#include <vector>

namespace moire_pcl {

/// Point matches between the two views of an uncalibrated pair.
struct CodeCorrespondences {
  std::vector<cv::Point2f> left, right;
  std::size_t size() const { return left.size(); }
};

/// One match per projector (column, row) code that both views see: the centroid of each view's
/// pixels carrying it (a code covers a few camera pixels where the projector is finer than the
/// cameras; its centroid is the sub-pixel position of one projector pixel). Code maps are CV_32S
/// (GrayCodeDecoder::decode), -1 where undecoded; the two maps of a view have one size. Codes
/// seen by fewer than `min_pixels` pixels in either view are left out. Throws ImageError.
CodeCorrespondences matchCodeCentroids(const cv::Mat& left_columns, const cv::Mat& left_rows,
                                       const cv::Mat& right_columns, const cv::Mat& right_rows, int min_pixels = 1);

class UncalibratedRectification {
 public:
  struct Params {
    /// RANSAC inlier distance to the epipolar line, px.
    double ransac_threshold_px = 1.0;
    /// Fewer matches, or a smaller share of RANSAC inliers, is refused (CalibrationError).
    std::size_t min_matches = 100;
    double min_inlier_ratio = 0.5;
    /// The right view is shifted along its rows so that the smallest disparity of the matches
    /// (their 1st percentile) is this: the rectified pair's disparities are then positive.
    double min_disparity_px = 16.0;
  };

  UncalibratedRectification() = default;
  /// Fundamental matrix (RANSAC) from the matches, then the rectifying homographies of its
  /// inliers. Throws CalibrationError when there are too few matches or inliers, or the
  /// homographies leave the matches' rows misaligned (vertical RMS above 2 px); ParameterError
  /// for bad params.
  static UncalibratedRectification compute(const CodeCorrespondences& matches, cv::Size image_size,
                                           const Params& params);
  static UncalibratedRectification compute(const CodeCorrespondences& matches, cv::Size image_size) {
    return compute(matches, image_size, Params());
  }

  bool empty() const { return size_.area() == 0; }
  cv::Size imageSize() const { return size_; }
  /// Raw pixel -> rectified pixel (apply to homogeneous pixel coordinates).
  const cv::Matx33d& leftHomography() const { return h_left_; }
  const cv::Matx33d& rightHomography() const { return h_right_; }
  const cv::Matx33d& fundamental() const { return f_; }
  std::size_t matches() const { return matches_; }
  std::size_t inliers() const { return inliers_; }
  /// Of the inliers, after rectification: RMS of y_L - y_R, and the 1st / 99th percentile of
  /// the disparity x_L - x_R, px.
  double verticalRmsPx() const { return vertical_rms_px_; }
  double minDisparityPx() const { return min_disparity_px_; }
  double maxDisparityPx() const { return max_disparity_px_; }

  /// A raw image of the left / right view, rectified (bilinear, same size, 0 outside).
  cv::Mat warpLeft(const cv::Mat& image) const;
  cv::Mat warpRight(const cv::Mat& image) const;
  /// Raw pixel of the left view -> its rectified position.
  cv::Point2d rectifyLeft(const cv::Point2d& p) const;
  cv::Point2d rectifyRight(const cv::Point2d& p) const;

 private:
  cv::Mat warp(const cv::Mat& image, const cv::Matx33d& h) const;
  cv::Size size_;
  cv::Matx33d h_left_ = cv::Matx33d::eye(), h_right_ = cv::Matx33d::eye(), f_ = cv::Matx33d::zeros();
  std::size_t matches_ = 0, inliers_ = 0;
  double vertical_rms_px_ = 0, min_disparity_px_ = 0, max_disparity_px_ = 0;
};

}  // namespace moire_pcl
