#pragma once
/// \file Recorded datasets: a folder with a manifest, the rig file and the images.
///
///   DIR/dataset.yml   manifest (OpenCV FileStorage YAML):
///                       format: moire_pcl-dataset, version: 1, rig: rig.yml, steps: N,
///                       frames: [ { left: [files], right: [files], stamp_us, seq,
///                                   pose: [x y z qw qx qy qz] (mm, optional) }, ... ]
///   DIR/rig.yml       the rig file (CONVENTIONS.md)
///   DIR/*.png         N images per camera per frame (8 or 16 bit)
///
/// File names in the manifest are relative to DIR. `moire_grab --record DIR` writes this format
/// from any source; ImageSequenceSource reads it.
#include "moire_pcl/io/frame_source.h"

#include <string>
#include <vector>

namespace moire_pcl {

/// One frame's entry in a manifest.
struct DatasetFrame {
  std::vector<std::string> left, right;  ///< relative to the dataset folder
  std::uint64_t stamp_us = 0;
  std::uint32_t seq = 0;
  bool has_pose = false;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
};

/// Reads a dataset folder; frames are loaded lazily, one per grab().
class ImageSequenceSource : public FrameSource {
 public:
  /// Throws IoError when the manifest is missing or malformed, RigError for a bad rig file.
  explicit ImageSequenceSource(const std::string& dir);

  bool grab(StereoFrame& frame) override;
  const StereoMoireRig& rig() const override { return rig_; }
  std::string name() const override { return "ImageSequenceSource"; }
  std::size_t size() const override { return frames_.size(); }
  bool rewind() override {
    next_ = 0;
    return true;
  }
  bool isRecorded() const override { return true; }

  /// Frame `index` (throws IoError past the end); does not move the read position.
  StereoFrame load(std::size_t index) const;
  /// The position of the next grab().
  std::size_t position() const { return next_; }
  void seek(std::size_t index) { next_ = index; }
  const DatasetFrame& entry(std::size_t index) const;
  std::string path(const std::string& relative) const;
  const std::string& directory() const { return dir_; }
  int steps() const { return steps_; }

 private:
  std::string dir_;
  StereoMoireRig rig_;
  int steps_ = 1;
  std::vector<DatasetFrame> frames_;
  std::size_t next_ = 0;
};

/// Writes a dataset folder frame by frame; the manifest is (re)written atomically by close(),
/// which the destructor calls. Throws IoError.
class DatasetWriter {
 public:
  DatasetWriter(const std::string& dir, const StereoMoireRig& rig);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  void write(const StereoFrame& frame);
  void close();
  std::size_t size() const { return frames_.size(); }

 private:
  std::string dir_;
  int steps_ = -1;
  std::vector<DatasetFrame> frames_;
  bool closed_ = false;
};

}  // namespace moire_pcl
