#pragma once
/// \file Depth from an absolute projector column (temporal unwrapping's output,
/// fringe/temporal_phase_unwrapper.h): no second camera, so no rectification.
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace moire_pcl {

/// Depth from an absolute projector column of the left camera's own (raw, distorted) pixels:
/// the pixel's ray (CameraModel::backproject, lens distortion undone) meets the plane of its
/// column (ProjectorModel::columnPlane). Temporal unwrapping needs no second camera, hence no
/// rectification: unlike the stereo reconstructor, which decodes rectified images, this works on
/// the images as the left camera took them. The rays are computed once, here.
class ProjectorColumnTriangulator {
 public:
  /// Throws RigError when the rig has no pinhole projector (a light-plane rig has no columns).
  explicit ProjectorColumnTriangulator(const StereoMoireRig& rig);

  /// `column`: CV_32F or CV_64F of the left image's size, NaN where there is none. `depth`:
  /// CV_32F, z in the left-camera frame (mm), NaN where the column is NaN or the ray meets the
  /// plane behind the camera; buffers reused. Throws ImageError for a wrong size or type.
  void depth(const cv::Mat& column, cv::Mat& depth_mm) const;
  /// The left pixel's ray direction (x, y, 1): the point is depth * ray.
  Eigen::Vector3d ray(int x, int y) const;

 private:
  ProjectorModel projector_;
  cv::Size size_;
  cv::Mat rays_;  // CV_64FC3, (x, y, 1) per left pixel
};

}  // namespace moire_pcl
