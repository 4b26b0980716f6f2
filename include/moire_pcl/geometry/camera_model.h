#pragma once
/// \file Pinhole camera with the OpenCV distortion model (see CONVENTIONS.md: pixel centres are
/// integer coordinates, camera frame is x right, y down, z forward, units mm).
#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <vector>

namespace moire_pcl {

/// Intrinsics of one camera: camera matrix, distortion and image size.
/// Distortion uses OpenCV's coefficient order (k1 k2 p1 p2 [k3 [k4 k5 k6 [s1..s4 [tx ty]]]]).
class CameraModel {
 public:
  CameraModel() = default;
  /// \param K 3x3 camera matrix, \param distortion 0, 4, 5, 8, 12 or 14 coefficients.
  CameraModel(const Eigen::Matrix3d& K, std::vector<double> distortion, cv::Size image_size);

  const Eigen::Matrix3d& K() const { return K_; }
  const std::vector<double>& distortion() const { return dist_; }
  cv::Size imageSize() const { return size_; }
  int width() const { return size_.width; }
  int height() const { return size_.height; }
  double fx() const { return K_(0, 0); }
  double fy() const { return K_(1, 1); }
  double cx() const { return K_(0, 2); }
  double cy() const { return K_(1, 2); }
  double skew() const { return K_(0, 1); }
  /// True when any distortion coefficient is non-zero.
  bool hasDistortion() const { return has_distortion_; }

  /// Camera-frame point to pixel (with distortion). Returns false for points at or behind the
  /// camera centre (z <= 0), leaving `pixel` untouched.
  bool project(const Eigen::Vector3d& X, Eigen::Vector2d& pixel) const;
  /// Pixel to ray direction (x, y, 1) in the camera frame, undoing distortion.
  Eigen::Vector3d backproject(const Eigen::Vector2d& pixel) const;
  /// Batch versions (one OpenCV call for many points).
  void backproject(const std::vector<cv::Point2d>& pixels, std::vector<Eigen::Vector3d>& rays) const;

  /// Normalised image coordinates (x/z, y/z) to pixel, with distortion.
  Eigen::Vector2d distortNormalized(const Eigen::Vector2d& xy) const;

  /// True when the pixel lies on the sensor, [-0.5, w-0.5] x [-0.5, h-0.5].
  bool contains(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() <= size_.width - 0.5 &&
           pixel.y() <= size_.height - 0.5;
  }

  /// The same camera without distortion.
  CameraModel undistorted() const { return CameraModel(K_, {}, size_); }
  /// OpenCV forms, for calls into calib3d.
  cv::Matx33d cvK() const;
  cv::Mat cvDistortion() const;  ///< 1xN CV_64F, empty when there is none

 private:
  Eigen::Matrix3d K_ = Eigen::Matrix3d::Identity();
  std::vector<double> dist_;
  cv::Size size_{0, 0};
  bool has_distortion_ = false;
};

}  // namespace moire_pcl
