#include "moire_pcl/ros/ros_frames.h"

#include "moire_pcl/common/exceptions.h"

#include <algorithm>
#include <limits>

namespace moire_pcl {

namespace {
// X_b = R X_a + T (mm), the rig file's form, as the pose of b in a (tf2's form), in metres.
RigTransform poseOf(const std::string& a, const std::string& b, const Eigen::Matrix3d& R, const Eigen::Vector3d& T_mm) {
  RigTransform t;
  t.parent = a;
  t.child = b;
  t.rotation = Eigen::Quaterniond(R.transpose()).normalized();
  t.translation_m = -(R.transpose() * T_mm) * 1e-3;
  return t;
}
}  // namespace

std::vector<RigTransform> rigTransforms(const StereoMoireRig& rig, const RosFrameIds& frames) {
  std::vector<RigTransform> out;
  out.push_back(poseOf(frames.left, frames.right, rig.R(), rig.T()));
  if (rig.hasProjector()) out.push_back(poseOf(frames.left, frames.projector, rig.projector().R(), rig.projector().T()));
  return out;
}

RigTransform sensorTransform(const FrameHeader& frame, const RosFrameIds& frames) {
  RigTransform t;
  t.parent = frames.world;
  t.child = frames.left;
  t.translation_m = frame.sensor_origin.head<3>().cast<double>();
  t.rotation = frame.sensor_orientation.cast<double>().normalized();
  return t;
}

RosStamp toRosStamp(std::uint64_t stamp_us) {
  if (stamp_us == 0)
    throw ParameterError("frame stamp is 0: ROS reads it as 'no time' (give simulated sources a start stamp, "
                         "SimulatedSource::Params::start_stamp_us, or restamp the recording)");
  const std::uint64_t sec = stamp_us / 1000000;
  if (sec > std::numeric_limits<std::uint32_t>::max())
    throw ParameterError("frame stamp " + std::to_string(stamp_us) + " us is past ROS 1's time range (2106)");
  return {static_cast<std::uint32_t>(sec), static_cast<std::uint32_t>((stamp_us % 1000000) * 1000)};
}

std::string rosImageEncoding(const cv::Mat& image) {
  if (image.type() == CV_8UC1) return "mono8";
  if (image.type() == CV_16UC1) return "mono16";
  throw ImageError("image of OpenCV type " + std::to_string(image.type()) + " has no ROS encoding here (8- or 16-bit grayscale)");
}

RosCameraInfo rosCameraInfo(const CameraModel& camera) {
  RosCameraInfo info;
  info.width = static_cast<std::uint32_t>(camera.width());
  info.height = static_cast<std::uint32_t>(camera.height());
  const std::vector<double>& d = camera.distortion();
  const bool extra_zero = d.size() <= 8 || std::all_of(d.begin() + 8, d.end(), [](double v) { return v == 0.0; });
  if (d.size() <= 5) {
    info.distortion_model = "plumb_bob";
    info.D = d;
    info.D.resize(5, 0.0);
  } else if (extra_zero) {
    info.distortion_model = "rational_polynomial";
    info.D.assign(d.begin(), d.begin() + std::min<std::size_t>(d.size(), 8));
    info.D.resize(8, 0.0);
  } else {
    info.distortion_model = "opencv";
    info.D = d;
  }
  const Eigen::Matrix3d& K = camera.K();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      info.K[3 * r + c] = K(r, c);
      info.R[3 * r + c] = r == c ? 1.0 : 0.0;
      info.P[4 * r + c] = K(r, c);
    }
    info.P[4 * r + 3] = 0.0;
  }
  return info;
}

}  // namespace moire_pcl
