#pragma once
/// \file Row alignment of a stereo rig. The reconstruction works on rows: a scene point shows in
/// the same row of both images. A rig that is already so (R = I, T along x, equal fy and cy, no
/// distortion) is used as it is; any other rig is undistorted and rectified once (OpenCV
/// stereoRectify + precomputed remap tables), and points are rotated back into the left-camera
/// frame afterwards.
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>

namespace moire_pcl {

class StereoRectification {
 public:
  struct Params {
    /// stereoRectify's alpha: -1 default scaling, 0 only valid pixels, 1 all source pixels.
    double alpha = -1.0;
    /// Tolerance of the row-alignment test that lets images through unchanged.
    double row_aligned_tolerance = 1e-9;
  };

  StereoRectification() = default;
  /// Throws RigError when the right camera is not to the right of the left one (T.x >= 0 in the
  /// rectified frame) or the baseline is mostly vertical.
  explicit StereoRectification(const StereoMoireRig& rig);
  StereoRectification(const StereoMoireRig& rig, const Params& params);

  /// True when the rig is row-aligned already (no remapping, rectified frame = left frame).
  bool isIdentity() const { return identity_; }
  cv::Size imageSize() const { return size_; }
  // Rectified pinhole geometry: both cameras share fx, fy, cy and differ by a baseline along x.
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cxLeft() const { return cx_l_; }
  double cxRight() const { return cx_r_; }
  double cy() const { return cy_; }
  double baseline() const { return baseline_; }  ///< mm, > 0
  /// X_rect = rotation() * X_left.
  const Eigen::Matrix3d& rotation() const { return R1_; }

  /// Rectified image of the left / right camera (a shallow copy when isIdentity()).
  void rectifyLeft(const cv::Mat& in, cv::Mat& out) const;
  void rectifyRight(const cv::Mat& in, cv::Mat& out) const;

  /// Throws ImageError (naming `what`) unless `image` is a non-empty 8- or 16-bit grayscale
  /// image of the rig's size: what the rectification and the edge detector accept.
  void checkImage(const cv::Mat& image, const std::string& what) const;
  /// checkImage() for both cameras, and the same bit depth for both.
  void checkPair(const cv::Mat& left, const cv::Mat& right) const;

  Eigen::Vector4d planeToRectified(const Eigen::Vector4d& plane_left) const;
  Eigen::Vector3d pointToLeft(const Eigen::Vector3d& X_rect) const { return R1_.transpose() * X_rect; }

 private:
  bool identity_ = true;
  cv::Size size_;
  double fx_ = 1, fy_ = 1, cx_l_ = 0, cx_r_ = 0, cy_ = 0, baseline_ = 0;
  Eigen::Matrix3d R1_ = Eigen::Matrix3d::Identity();
  cv::Mat map_l1_, map_l2_, map_r1_, map_r2_;
};

}  // namespace moire_pcl
