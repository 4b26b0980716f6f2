#include "moire_pcl/io/frame_source.h"

#include "moire_pcl/common/exceptions.h"

#include <algorithm>
#include <thread>

namespace moire_pcl {

ThrottledSource::ThrottledSource(Ptr inner, std::size_t max_frames, double max_fps)
    : inner_(std::move(inner)), max_frames_(max_frames), max_fps_(max_fps), next_(std::chrono::steady_clock::now()) {
  if (!inner_) throw ParameterError("ThrottledSource needs a source");
  if (max_fps < 0) throw ParameterError("ThrottledSource: max_fps must be >= 0");
}

std::size_t ThrottledSource::size() const {
  const std::size_t n = inner_->size();
  if (max_frames_ == 0) return n;
  return n == 0 ? max_frames_ : std::min(n, max_frames_);
}

bool ThrottledSource::rewind() {
  produced_ = 0;
  return inner_->rewind();
}

bool ThrottledSource::grab(StereoFrame& frame) {
  if (max_frames_ && produced_ >= max_frames_) return false;
  if (max_fps_ > 0) {
    std::this_thread::sleep_until(next_);
    next_ = std::max(next_, std::chrono::steady_clock::now()) +
            std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / max_fps_));
  }
  if (!inner_->grab(frame)) return false;
  ++produced_;
  return true;
}

}  // namespace moire_pcl
