#include "moire_pcl/ros/ros1_bag_writer.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/common/atomic_file.h"
#include "moire_pcl/ros/ros1_messages.h"

#include <pcl/common/io.h>  // copyPointCloud
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>

namespace moire_pcl {
namespace ros1 {

struct BagWriter::Impl {
  StereoMoireRig rig;
  Params params;
  std::string tmp;
  rosbag::Bag bag;
  std::mutex mutex;
  std::size_t frames = 0;
  std::int64_t offset_us = 0;  // Params::restamp
  bool open = false;
  pcl::PointCloud<pcl::PointXYZ> xyz;  // reused for Params::intensity = false

  // Closes the bag and removes the temporary file (never throws: a destructor calls it).
  void discard() noexcept {
    if (!open) return;
    open = false;
    try {
      bag.close();
    } catch (...) {
    }
    std::remove(tmp.c_str());
  }
};

namespace {
rosbag::compression::CompressionType compressionFrom(const std::string& s) {
  if (s == "none") return rosbag::compression::Uncompressed;
  if (s == "lz4") return rosbag::compression::LZ4;
  if (s == "bz2") return rosbag::compression::BZ2;
  throw ParameterError("bag compression '" + s + "' is none of none, lz4, bz2");
}
}  // namespace

BagWriter::BagWriter(const std::string& path, const StereoMoireRig& rig) : BagWriter(path, rig, Params()) {}

BagWriter::BagWriter(const std::string& path, const StereoMoireRig& rig, const Params& params)
    : path_(path), impl_(std::make_unique<Impl>()) {
  if (path.empty()) throw ParameterError("bag path is empty");
  impl_->rig = rig;
  impl_->params = params;
  impl_->tmp = temporaryPathFor(path, ".bag");
  const auto compression = compressionFrom(params.compression);
  try {
    impl_->bag.open(impl_->tmp, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    std::remove(impl_->tmp.c_str());
    throw IoError("cannot write bag '" + path + "': " + e.what());
  }
  impl_->open = true;
  impl_->bag.setCompression(compression);
}

BagWriter::~BagWriter() { impl_->discard(); }

void BagWriter::write(const pcl::PointCloud<pcl::PointXYZI>& cloud, const StereoFrame& frame) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->open) throw StateError("bag '" + path_ + "' is closed");
  const Params& p = impl_->params;
  if (p.restamp && impl_->frames == 0) {
    const auto now = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch());
    impl_->offset_us = static_cast<std::int64_t>(now.count()) - static_cast<std::int64_t>(frame.stamp_us);
  }
  const std::uint64_t stamp_us = static_cast<std::uint64_t>(static_cast<std::int64_t>(frame.stamp_us) + impl_->offset_us);
  const ros::Time t = toRosTime(stamp_us);  // checks the stamp before anything is written
  try {
    rosbag::Bag& bag = impl_->bag;
    // tf2's static transforms: latched for the whole run, so once, with the first frame's stamp.
    if (impl_->frames == 0) bag.write(RosTopics::tfStatic(), t, toTFMessage(rigTransforms(impl_->rig, p.frames), stamp_us));
    if (!p.frames.world.empty())
      bag.write(RosTopics::tf(), t, toTFMessage({sensorTransform(headerOf(frame), p.frames)}, stamp_us));
    // The frame's stamp (the cloud's header has it too, unless restamped).
    if (p.intensity) {
      bag.write(p.topics.points(), t, toPointCloud2(cloud, p.frames.left, stamp_us));
    } else {
      pcl::copyPointCloud(cloud, impl_->xyz);
      bag.write(p.topics.points(), t, toPointCloud2(impl_->xyz, p.frames.left, stamp_us));
    }
    if (p.images) {
      const auto side = [&](const std::vector<cv::Mat>& images, const CameraModel& camera, const std::string& frame_id,
                            const std::string& image_topic, const std::string& info_topic) {
        const auto info = toCameraInfo(camera, stamp_us, frame.seq, frame_id);
        for (const cv::Mat& image : images) {
          bag.write(image_topic, t, toImage(image, stamp_us, frame.seq, frame_id));
          bag.write(info_topic, t, info);
        }
      };
      side(frame.left, impl_->rig.left(), p.frames.left, p.topics.leftImage(), p.topics.leftInfo());
      side(frame.right, impl_->rig.right(), p.frames.right, p.topics.rightImage(), p.topics.rightInfo());
    }
  } catch (const rosbag::BagException& e) {
    throw IoError("cannot write bag '" + path_ + "': " + e.what());
  }
  ++impl_->frames;
}

void BagWriter::close() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->open) throw StateError("bag '" + path_ + "' is closed");
  try {
    impl_->bag.close();  // writes the index: only now is the bag readable
  } catch (const rosbag::BagException& e) {
    impl_->discard();
    throw IoError("cannot write bag '" + path_ + "': " + e.what());
  }
  impl_->open = false;
  commitTemporaryFile(impl_->tmp, path_);  // removes the temporary and throws IoError on failure
}

std::size_t BagWriter::framesWritten() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->frames;
}

}  // namespace ros1
}  // namespace moire_pcl
