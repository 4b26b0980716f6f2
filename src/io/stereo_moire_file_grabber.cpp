#include "moire_pcl/io/stereo_moire_file_grabber.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/io/impl/stereo_moire_file_grabber.hpp"

#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include <chrono>

namespace moire_pcl {

StereoMoireFileGrabberBase::StereoMoireFileGrabberBase(const std::string& dir, float fps, bool repeat,
                                                       const StereoReconstructor::Params& params)
    : source_(dir), reconstructor_(StereoReconstructor::create(source_.rig(), params)), fps_(fps), repeat_(repeat) {
  if (!(fps >= 0)) throw ParameterError("StereoMoireFileGrabber: frames_per_second must be >= 0");
  sig_file_name_ = createSignal<sig_cb_moire_file_name>();
  sig_error_ = createSignal<sig_cb_moire_error>();
}

StereoMoireFileGrabberBase::~StereoMoireFileGrabberBase() noexcept {
  try {
    stop();
  } catch (...) {
  }
}

std::string StereoMoireFileGrabberBase::getLeftFileNameAtIndex(std::size_t idx) const {
  return source_.path(source_.entry(idx).left.front());
}

bool StereoMoireFileGrabberBase::getCloudAt(std::size_t idx, pcl::PCLPointCloud2& blob, Eigen::Vector4f& origin,
                                            Eigen::Quaternionf& orientation) const {
  if (idx >= source_.size()) return false;
  pcl::PointCloud<pcl::PointXYZI> cloud;
  cloudAt(idx, cloud);
  pcl::toPCLPointCloud2(cloud, blob);
  origin = cloud.sensor_origin_;
  orientation = cloud.sensor_orientation_;
  return true;
}

bool StereoMoireFileGrabberBase::publishNext() {
  // One publication at a time, in order; the lock is recursive so that a slot may call
  // trigger() or rewind() itself.
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  if (source_.size() == 0) return false;
  if (next_ >= source_.size()) {
    if (!repeat_) return false;
    next_ = 0;
  }
  publish(next_++);
  return true;
}

bool StereoMoireFileGrabberBase::trigger() { return publishNext(); }

void StereoMoireFileGrabberBase::rewind() {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  next_ = 0;
}

void StereoMoireFileGrabberBase::start() {
  if (fps_ <= 0) {  // trigger mode, as pcl::PCDGrabber: each start() publishes one frame
    publishNext();
    return;
  }
  if (std::this_thread::get_id() == play_id_.load())
    throw StateError("StereoMoireFileGrabber::start() called from one of its own slots");
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  if (running_ && !stop_requested_) return;
  if (thread_.joinable()) thread_.join();  // a run that ended, or was stopped from a slot
  stop_requested_ = false;
  running_ = true;
  thread_ = std::thread(&StereoMoireFileGrabberBase::playLoop, this);
}

void StereoMoireFileGrabberBase::stop() {
  // From a slot on the playback thread: only ask it to end (see StereoMoireGrabber::stop).
  if (std::this_thread::get_id() == play_id_.load()) {
    stop_requested_ = true;
    return;
  }
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  stop_requested_ = true;
  if (thread_.joinable()) thread_.join();
  running_ = false;
}

void StereoMoireFileGrabberBase::signalError(const std::string& what) {
  try {
    if (sig_error_->num_slots() > 0) (*sig_error_)(what);
  } catch (...) {  // a throwing error slot must not terminate the process from our thread
  }
}

void StereoMoireFileGrabberBase::playLoop() {
  play_id_ = std::this_thread::get_id();
  using clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(1.0 / fps_));
  auto next = clock::now();
  try {
    while (!stop_requested_) {
      if (!publishNext()) break;
      next += period;
      // Sleep in short slices so that stop() is prompt.
      while (!stop_requested_ && clock::now() < next)
        std::this_thread::sleep_for(std::min<clock::duration>(next - clock::now(), std::chrono::milliseconds(5)));
    }
  } catch (const std::exception& e) {  // a broken frame ends playback (trigger() throws instead)
    signalError(e.what());
  } catch (...) {
    signalError("unknown error");
  }
  running_ = false;
  play_id_ = std::thread::id();
}

template class StereoMoireFileGrabber<pcl::PointXYZ>;
template class StereoMoireFileGrabber<pcl::PointXYZI>;

}  // namespace moire_pcl
