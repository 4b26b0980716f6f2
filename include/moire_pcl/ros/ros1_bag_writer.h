#pragma once
/// \file A ROS 1 bag of the grabber's output, written without a ROS master (what
/// `moire_grab --rosbag` runs):
///
///   moire_pcl::ros1::BagWriter bag("run.bag", grabber.source().rig());
///   grabber.connect<StereoMoireGrabber::sig_cb_moire_point_cloud_images>(
///       [&](const auto& cloud, const auto& frame) { bag.write(*cloud, *frame); });
///   grabber.start(); ... grabber.stop();
///   bag.close();  // only now does run.bag appear
///
/// Per frame: the cloud on RosTopics::points(), and (Params::images) each camera image with its
/// camera info, in pattern-step order, all stamped with the frame's stamp; with RosFrameIds::world set, the sensor pose on
/// /tf. Once, at the first frame's stamp: the rig's transforms on /tf_static. Topics, frame ids and units:
/// ros_frames.h, docs/ros.md.
///
/// The bag is written to a temporary file beside `path` and renamed into place by close(), so a
/// run that fails (or a writer destroyed without close()) leaves no half-written bag behind and an
/// existing `path` untouched (atomic_file.h). The ROS headers stay in the .cpp: users of this
/// header need none.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"
#include "moire_pcl/ros/ros_frames.h"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <memory>
#include <string>

namespace moire_pcl {
namespace ros1 {

class BagWriter {
 public:
  struct Params {
    RosFrameIds frames;
    RosTopics topics;
    bool images = true;     ///< the camera images and camera infos, beside the clouds
    bool intensity = true;  ///< x y z intensity; false: x y z only
    /// Chunk compression: "none", "lz4" (default: an organized stripe cloud is mostly NaN, and
    /// every ROS 1 reader decompresses LZ4) or "bz2".
    std::string compression = "lz4";
    /// Shift every stamp by one offset so that the first frame is stamped with the wall clock
    /// when it is written (spacing kept): for recordings whose stamps start at 0.
    bool restamp = false;
  };

  /// Opens the temporary bag. IoError when it cannot be created (no such folder, no permission),
  /// ParameterError for an unknown compression.
  BagWriter(const std::string& path, const StereoMoireRig& rig);
  BagWriter(const std::string& path, const StereoMoireRig& rig, const Params& params);
  /// Without close(): closes and removes the temporary bag; `path` is left as it was.
  ~BagWriter();
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  /// One frame: its cloud (metres, as the grabber makes it) and its images, all stamped with the
  /// frame's stamp. Thread-safe (one frame at a time). ParameterError for a zero stamp
  /// (ros_frames.h: toRosStamp; see Params::restamp), StateError after close(), IoError when the
  /// disk write fails.
  void write(const pcl::PointCloud<pcl::PointXYZI>& cloud, const StereoFrame& frame);
  /// Finishes the bag and renames it to `path`. IoError on failure (the temporary bag is removed).
  void close();

  std::size_t framesWritten() const;
  const std::string& path() const { return path_; }

 private:
  struct Impl;
  std::string path_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ros1
}  // namespace moire_pcl
