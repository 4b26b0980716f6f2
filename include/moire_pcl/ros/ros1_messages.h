#pragma once
/// \file moire_pcl data as ROS 1 messages: the cloud as sensor_msgs/PointCloud2, the frame's
/// images as sensor_msgs/Image and CameraInfo, the rig as tf2_msgs/TFMessage. Everything ROS-free
/// (frame ids, metres, stamps, encodings) is decided in ros_frames.h; this file only fills the
/// messages, so a ROS 2 port is this file with rclcpp's types (and builtin_interfaces::Time).
///
/// Clouds: metres in the left camera's optical frame (REP 103), organized clouds stay organized
/// (NaN holes, is_dense = false), fields x y z [intensity] as float32 (pcl_conversions' layout).
#include "moire_pcl/ros/ros_frames.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace moire_pcl {
namespace ros1 {

/// toRosStamp() as a ros::Time (ParameterError for a zero stamp).
ros::Time toRosTime(std::uint64_t stamp_us);

/// The cloud with stamp and seq from its header and `frame_id` (the left camera's optical frame;
/// the library's own header name, "moire_left", is not a ROS frame). Points are copied as they
/// are: they are in metres already. Instantiated for pcl::PointXYZ and pcl::PointXYZI.
template <typename PointT>
sensor_msgs::PointCloud2 toPointCloud2(const pcl::PointCloud<PointT>& cloud, const std::string& frame_id);
/// The same, stamped with `stamp_us` instead of the cloud's own stamp.
template <typename PointT>
sensor_msgs::PointCloud2 toPointCloud2(const pcl::PointCloud<PointT>& cloud, const std::string& frame_id,
                                       std::uint64_t stamp_us);

/// A grayscale image (mono8 / mono16), pixels copied.
sensor_msgs::Image toImage(const cv::Mat& image, std::uint64_t stamp_us, std::uint32_t seq, const std::string& frame_id);

/// The camera's intrinsics for its raw images (rosCameraInfo()).
sensor_msgs::CameraInfo toCameraInfo(const CameraModel& camera, std::uint64_t stamp_us, std::uint32_t seq,
                                     const std::string& frame_id);

/// The rig's transforms (rigTransforms()) stamped, for /tf_static.
tf2_msgs::TFMessage toTFMessage(const std::vector<RigTransform>& transforms, std::uint64_t stamp_us);

}  // namespace ros1
}  // namespace moire_pcl
