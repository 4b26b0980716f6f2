#pragma once
/// \file What the ROS layer publishes, without ROS: frame ids, topic names, the rig's static
/// transforms in metres, stamps, image encodings and camera-info content. The ROS 1 messages
/// (ros1_messages.h) and the bag writer (ros1_bag_writer.h) are thin wrappers of this; a ROS 2
/// port reuses it unchanged and replaces only those two files.
///
/// Frames (REP 103): every moire frame is an *optical* frame, x right, y down, z forward: the
/// OpenCV axes the rig file uses (CONVENTIONS.md), hence the `_optical_frame` suffix. The cloud is
/// in the left camera's frame. Units (REP 103): metres. Clouds are in metres already (the
/// library's convention); the rig file is in millimetres, so its translations are divided by 1000
/// here, once.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/geometry/camera_model.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace moire_pcl {

/// Frame ids of the rig. The cloud's frame is `left`.
struct RosFrameIds {
  std::string left = "moire_left_optical_frame";
  std::string right = "moire_right_optical_frame";
  std::string projector = "moire_projector_optical_frame";
  /// When set, each frame's sensor pose (StereoFrame::sensor_origin / sensor_orientation, the
  /// left camera in a fixed world frame, metres) is published on /tf as world -> left. Empty
  /// (default): no /tf, the rig alone is described (on /tf_static).
  std::string world;
};

/// Topic names, all under one namespace (`ns`, "/moire" by default).
struct RosTopics {
  std::string ns = "/moire";
  std::string points() const { return ns + "/points"; }                  ///< sensor_msgs/PointCloud2
  std::string leftImage() const { return ns + "/left/image_raw"; }       ///< sensor_msgs/Image
  std::string rightImage() const { return ns + "/right/image_raw"; }
  std::string leftInfo() const { return ns + "/left/camera_info"; }      ///< sensor_msgs/CameraInfo
  std::string rightInfo() const { return ns + "/right/camera_info"; }
  static std::string tfStatic() { return "/tf_static"; }                ///< tf2_msgs/TFMessage
  static std::string tf() { return "/tf"; }                             ///< RosFrameIds::world only
};

/// One static transform as tf2 states it: the pose of `child` in `parent`, i.e.
/// X_parent = rotation * X_child + translation_m, in metres.
struct RigTransform {
  std::string parent, child;
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
};

/// The rig's static transforms: left -> right camera, and left -> projector when the rig has a
/// pinhole projector (a rig given by light planes only, or cameras only, has no projector pose).
/// From X_right = R X_left + T (mm): X_left = R^T X_right - R^T T / 1000 (m).
std::vector<RigTransform> rigTransforms(const StereoMoireRig& rig, const RosFrameIds& frames = RosFrameIds());

/// The pose of the left camera in `frames.world` from a frame's sensor pose (metres already).
RigTransform sensorTransform(const FrameHeader& frame, const RosFrameIds& frames);

/// A ROS time: seconds and nanoseconds since the epoch.
struct RosStamp {
  std::uint32_t sec = 0, nsec = 0;
};
/// Microseconds since the epoch (pcl::PCLHeader::stamp, StereoFrame::stamp_us) as a ROS time.
/// Throws ParameterError for 0 (ROS reads a zero stamp as "no time", and rosbag refuses it) and
/// for stamps past 2106 (ROS 1's 32-bit seconds).
RosStamp toRosStamp(std::uint64_t stamp_us);

/// sensor_msgs/Image encoding of a grayscale image: "mono8" (CV_8UC1) or "mono16" (CV_16UC1);
/// ImageError for anything else (the rig's images are grayscale, CONVENTIONS.md).
std::string rosImageEncoding(const cv::Mat& image);

/// sensor_msgs/CameraInfo content of a camera (the raw images, not rectified: R = I, P = [K|0]).
struct RosCameraInfo {
  std::uint32_t width = 0, height = 0;
  /// "plumb_bob" (k1 k2 p1 p2 k3: 0, 4 or 5 OpenCV coefficients, padded to 5) or
  /// "rational_polynomial" (8, or 12/14 whose thin-prism and tilt terms are zero). Other 12/14
  /// coefficient sets keep all of them under "opencv": ROS's image_geometry does not read that.
  std::string distortion_model;
  std::vector<double> D;
  double K[9] = {0}, R[9] = {0}, P[12] = {0};  ///< row-major
};
RosCameraInfo rosCameraInfo(const CameraModel& camera);

}  // namespace moire_pcl
