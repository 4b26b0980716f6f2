#pragma once
/// \file One frame of the rig: the images of both cameras (one per pattern step), with its
/// time stamp, sequence number and, when known, the sensor pose in a fixed world frame.
#include "moire_pcl/common/exceptions.h"
// Not used here: reconstruction/stereo_reconstructor.h (toCloud<PointT>) tests
// MOIRE_PCL_NO_PRECOMPILE and includes this header first, so PCL_NO_PRECOMPILE reaches it this way.
#include "moire_pcl/common/precompile.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace moire_pcl {

struct StereoFrame {
  std::vector<cv::Mat> left;   ///< N grayscale images (CV_8U or CV_16U), N = pattern steps
  std::vector<cv::Mat> right;  ///< same count, size and depth as `left`
  std::uint64_t stamp_us = 0;  ///< microseconds since the epoch (pcl::PCLHeader::stamp)
  std::uint32_t seq = 0;       ///< frame counter
  /// Pose of the left camera in the world (for moving rigs); identity when unknown.
  /// Written into the cloud's sensor_origin_ / sensor_orientation_.
  Eigen::Vector4f sensor_origin = Eigen::Vector4f(0, 0, 0, 1);
  Eigen::Quaternionf sensor_orientation = Eigen::Quaternionf::Identity();

  bool empty() const { return left.empty() || right.empty(); }
};

/// What a frame's cloud takes from the frame: time stamp, sequence number and sensor pose.
struct FrameHeader {
  std::uint64_t stamp_us = 0;
  std::uint32_t seq = 0;
  Eigen::Vector4f sensor_origin = Eigen::Vector4f(0, 0, 0, 1);
  Eigen::Quaternionf sensor_orientation = Eigen::Quaternionf::Identity();
};
inline FrameHeader headerOf(const StereoFrame& f) { return {f.stamp_us, f.seq, f.sensor_origin, f.sensor_orientation}; }

/// Throws ImageError unless the frame holds exactly one image per camera (a single-shot stripe
/// frame); `who` names the reconstruction in the message.
inline void requireSingleShot(const StereoFrame& frame, const std::string& who) {
  if (frame.left.size() != 1 || frame.right.size() != 1)
    throw ImageError(who + " needs one image per camera; the frame has " + std::to_string(frame.left.size()) +
                     " left and " + std::to_string(frame.right.size()) + " right");
}

}  // namespace moire_pcl
