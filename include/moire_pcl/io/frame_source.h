#pragma once
/// \file Where frames come from: the virtual rig, a recorded dataset, or two video devices. A
/// StereoMoireGrabber composes a source and a reconstructor, so live, recorded and simulated
/// frames take the same path.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/geometry/stereo_moire_rig.h"

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

namespace moire_pcl {

class FrameSource {
 public:
  using Ptr = std::shared_ptr<FrameSource>;
  virtual ~FrameSource() = default;

  /// Fills the next frame; false at the end of the stream. Throws (moire_pcl::Error) when a frame
  /// cannot be produced (unreadable file, device gone, size mismatch).
  virtual bool grab(StereoFrame& frame) = 0;
  /// The rig that took (or renders) the frames.
  virtual const StereoMoireRig& rig() const = 0;
  virtual std::string name() const = 0;
  /// Number of frames when known, 0 for endless or unknown streams.
  virtual std::size_t size() const { return 0; }
  /// Back to the first frame; false for sources that cannot seek.
  virtual bool rewind() { return false; }
  /// True for recorded sources, whose frames should not be dropped by a grabber.
  virtual bool isRecorded() const { return false; }
};

/// Another source, limited to `max_frames` (0 = all) and paced to at most `max_fps`
/// (0 = as fast as it comes): replaying a recording in real time, or a bounded live run.
class ThrottledSource : public FrameSource {
 public:
  ThrottledSource(Ptr inner, std::size_t max_frames, double max_fps);
  bool grab(StereoFrame& frame) override;
  const StereoMoireRig& rig() const override { return inner_->rig(); }
  std::string name() const override { return inner_->name(); }
  std::size_t size() const override;
  bool rewind() override;
  bool isRecorded() const override { return inner_->isRecorded(); }

 private:
  Ptr inner_;
  std::size_t max_frames_, produced_ = 0;
  double max_fps_;
  std::chrono::steady_clock::time_point next_;
};

}  // namespace moire_pcl
