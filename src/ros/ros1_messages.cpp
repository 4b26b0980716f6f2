#include "moire_pcl/ros/ros1_messages.h"

#include "moire_pcl/common/exceptions.h"

#include <pcl/conversions.h>
#include <pcl_conversions/pcl_conversions.h>

#include <algorithm>
#include <cstring>

namespace moire_pcl {
namespace ros1 {

namespace {
std_msgs::Header header(std::uint64_t stamp_us, std::uint32_t seq, const std::string& frame_id) {
  std_msgs::Header h;
  h.stamp = toRosTime(stamp_us);
  h.seq = seq;
  h.frame_id = frame_id;
  return h;
}
}  // namespace

ros::Time toRosTime(std::uint64_t stamp_us) {
  const RosStamp s = toRosStamp(stamp_us);
  return ros::Time(s.sec, s.nsec);
}

template <typename PointT>
sensor_msgs::PointCloud2 toPointCloud2(const pcl::PointCloud<PointT>& cloud, const std::string& frame_id,
                                       std::uint64_t stamp_us) {
  std_msgs::Header h = header(stamp_us, cloud.header.seq, frame_id);  // checks the stamp before the copy
  sensor_msgs::PointCloud2 msg;
  pcl::toROSMsg(cloud, msg);  // fields, layout, width/height, is_dense, is_bigendian
  msg.header = std::move(h);
  return msg;
}
template <typename PointT>
sensor_msgs::PointCloud2 toPointCloud2(const pcl::PointCloud<PointT>& cloud, const std::string& frame_id) {
  return toPointCloud2(cloud, frame_id, cloud.header.stamp);
}
#define MOIRE_PCL_ROS1_CLOUD(PointT)                                                                             \
  template sensor_msgs::PointCloud2 toPointCloud2(const pcl::PointCloud<PointT>&, const std::string&);          \
  template sensor_msgs::PointCloud2 toPointCloud2(const pcl::PointCloud<PointT>&, const std::string&, std::uint64_t);
MOIRE_PCL_ROS1_CLOUD(pcl::PointXYZ)
MOIRE_PCL_ROS1_CLOUD(pcl::PointXYZI)
#undef MOIRE_PCL_ROS1_CLOUD

sensor_msgs::Image toImage(const cv::Mat& image, std::uint64_t stamp_us, std::uint32_t seq, const std::string& frame_id) {
  sensor_msgs::Image msg;
  msg.encoding = rosImageEncoding(image);
  msg.header = header(stamp_us, seq, frame_id);
  msg.width = static_cast<std::uint32_t>(image.cols);
  msg.height = static_cast<std::uint32_t>(image.rows);
  msg.is_bigendian = 0;  // host order (little-endian here) for mono16
  const std::size_t row_bytes = image.cols * image.elemSize();
  msg.step = static_cast<std::uint32_t>(row_bytes);
  msg.data.resize(row_bytes * image.rows);
  for (int r = 0; r < image.rows; ++r) std::memcpy(msg.data.data() + r * row_bytes, image.ptr(r), row_bytes);
  return msg;
}

sensor_msgs::CameraInfo toCameraInfo(const CameraModel& camera, std::uint64_t stamp_us, std::uint32_t seq,
                                     const std::string& frame_id) {
  const RosCameraInfo info = rosCameraInfo(camera);
  sensor_msgs::CameraInfo msg;
  msg.header = header(stamp_us, seq, frame_id);
  msg.width = info.width;
  msg.height = info.height;
  msg.distortion_model = info.distortion_model;
  msg.D = info.D;
  std::copy(std::begin(info.K), std::end(info.K), msg.K.begin());
  std::copy(std::begin(info.R), std::end(info.R), msg.R.begin());
  std::copy(std::begin(info.P), std::end(info.P), msg.P.begin());
  return msg;
}

tf2_msgs::TFMessage toTFMessage(const std::vector<RigTransform>& transforms, std::uint64_t stamp_us) {
  tf2_msgs::TFMessage msg;
  for (const RigTransform& t : transforms) {
    geometry_msgs::TransformStamped ts;
    ts.header = header(stamp_us, 0, t.parent);
    ts.child_frame_id = t.child;
    ts.transform.translation.x = t.translation_m.x();
    ts.transform.translation.y = t.translation_m.y();
    ts.transform.translation.z = t.translation_m.z();
    ts.transform.rotation.x = t.rotation.x();
    ts.transform.rotation.y = t.rotation.y();
    ts.transform.rotation.z = t.rotation.z();
    ts.transform.rotation.w = t.rotation.w();
    msg.transforms.push_back(ts);
  }
  return msg;
}

}  // namespace ros1
}  // namespace moire_pcl
