#include "moire_pcl/grabber/stereo_moire_file_grabber.h"

#include "moire_pcl/common/exceptions.h"
#include "moire_pcl/grabber/impl/stereo_moire_file_grabber.hpp"

#include <pcl/conversions.h>
#include <pcl/point_types.h>

#include <chrono>

namespace moire_pcl {

StereoMoireFileGrabberBase::StereoMoireFileGrabberBase(const std::string& dir, float fps, bool repeat,
                                                       const StereoReconstructor::Params& params)
    : GrabberBase(/*string_error_signal=*/false),
      source_(dir), reconstructor_(StereoReconstructor::create(source_.rig(), params)), fps_(fps), repeat_(repeat) {
  if (!(fps >= 0)) throw ParameterError("StereoMoireFileGrabber: frames_per_second must be >= 0");
  sig_file_name_ = createSignal<sig_cb_moire_file_name>();
}

StereoMoireFileGrabberBase::~StereoMoireFileGrabberBase() noexcept {
  try {
    stop();
  } catch (...) {
  }
}

std::unique_ptr<StereoReconstructor::Workspace> StereoMoireFileGrabberBase::takeWorkspace() const {
  {
    std::lock_guard<std::mutex> lock(workspace_mutex_);
    if (!workspaces_.empty()) {
      auto ws = std::move(workspaces_.back());
      workspaces_.pop_back();
      return ws;
    }
  }
  return reconstructor_->createWorkspace();
}

void StereoMoireFileGrabberBase::returnWorkspace(std::unique_ptr<Workspace> ws) const {
  std::lock_guard<std::mutex> lock(workspace_mutex_);
  workspaces_.push_back(std::move(ws));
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
  GrabberBase::start();
}

void StereoMoireFileGrabberBase::launchRun() {
  spawn([this] { playLoop(); });
}

void StereoMoireFileGrabberBase::playLoop() {
  using clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(1.0 / fps_));
  auto next = clock::now();
  try {
    while (!stopRequested()) {
      if (!publishNext()) break;
      next += period;
      // Sleep in short slices so that stop() is prompt.
      while (!stopRequested() && clock::now() < next)
        std::this_thread::sleep_for(std::min<clock::duration>(next - clock::now(), std::chrono::milliseconds(5)));
    }
  } catch (...) {  // a broken frame ends playback (trigger() throws instead)
    abortRun();
    signalError(std::current_exception());
  }
  endRun();
}

template class StereoMoireFileGrabber<pcl::PointXYZ>;
template class StereoMoireFileGrabber<pcl::PointXYZI>;

}  // namespace moire_pcl
