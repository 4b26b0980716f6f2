#pragma once
/// \file Two cv::VideoCapture inputs (device indices or video files), paired by frame index.
#include "moire_pcl/io/frame_source.h"

#include <opencv2/videoio.hpp>

namespace moire_pcl {

class VideoCaptureSource : public FrameSource {
 public:
  struct Params {
    int steps = 1;              ///< images per camera per frame (N for phase shifting)
    std::size_t max_frames = 0; ///< stop after this many frames; 0 = until a stream ends
    int api = cv::CAP_ANY;      ///< OpenCV capture back end
  };

  /// `left` and `right` are device indices ("0", "1") or video files; throws IoError naming the
  /// input that cannot be opened, and RigError for an invalid rig.
  VideoCaptureSource(const std::string& left, const std::string& right, const StereoMoireRig& rig);
  VideoCaptureSource(const std::string& left, const std::string& right, const StereoMoireRig& rig, const Params& params);

  /// Reads `steps` frames from each input (grab both, then retrieve, to keep them close in
  /// time), converts them to gray and checks them against the rig. False when a stream ends.
  bool grab(StereoFrame& frame) override;
  const StereoMoireRig& rig() const override { return rig_; }
  std::string name() const override { return "VideoCaptureSource"; }
  std::size_t size() const override;
  bool rewind() override;
  bool isRecorded() const override { return files_; }

 private:
  StereoMoireRig rig_;
  Params params_;
  cv::VideoCapture left_, right_;
  std::string left_name_, right_name_;
  bool files_ = false;
  std::size_t produced_ = 0;
};

}  // namespace moire_pcl
