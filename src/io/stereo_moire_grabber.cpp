#include "moire_pcl/io/stereo_moire_grabber.h"

#include "moire_pcl/common/exceptions.h"

#include <pcl/common/io.h>

namespace moire_pcl {

namespace {
FrameSource::Ptr checked(FrameSource::Ptr s) {
  if (!s) throw ParameterError("StereoMoireGrabber needs a frame source");
  return s;
}
bool blocking(const StereoMoireGrabber::Params& p, const FrameSource& s) {
  using Drop = StereoMoireGrabber::Params::Drop;
  return p.drop == Drop::Never || (p.drop == Drop::Auto && s.isRecorded());
}
}  // namespace

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source) : StereoMoireGrabber(std::move(source), Params()) {}

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source, const Params& params)
    : source_(checked(std::move(source))),
      params_(params),
      reconstructor_(source_->rig(), params.reconstruction),
      queue_(params.queue_capacity, blocking(params, *source_)) {
  sig_xyz_ = createSignal<sig_cb_moire_point_cloud>();
  sig_xyzi_ = createSignal<sig_cb_moire_point_cloud_i>();
  sig_images_ = createSignal<sig_cb_moire_images>();
  sig_xyzi_images_ = createSignal<sig_cb_moire_point_cloud_images>();
  sig_error_ = createSignal<sig_cb_moire_error>();
}

StereoMoireGrabber::~StereoMoireGrabber() noexcept {
  try {
    stop();
  } catch (...) {  // joining cannot really fail here; never throw from a destructor
  }
}

void StereoMoireGrabber::start() {
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  if (running_) return;
  // A run that ended by itself (end of stream, error) still has its threads to join.
  if (capture_thread_.joinable()) capture_thread_.join();
  if (process_thread_.joinable()) process_thread_.join();
  dropped_before_ += queue_.dropped();
  queue_.reset();
  stop_requested_ = false;
  {
    std::lock_guard<std::mutex> lock(fps_mutex_);
    frequency_.reset();
  }
  running_ = true;
  process_thread_ = std::thread(&StereoMoireGrabber::processLoop, this);
  capture_thread_ = std::thread(&StereoMoireGrabber::captureLoop, this);
}

void StereoMoireGrabber::stop() {
  stop_requested_ = true;
  queue_.stop();
  // A slot may call stop() on one of our own threads: there it only asks the threads to end
  // (they do by themselves; joining or locking here could deadlock against another stop()).
  const auto self = std::this_thread::get_id();
  if (self == capture_id_.load() || self == process_id_.load()) return;
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  if (capture_thread_.joinable()) capture_thread_.join();
  if (process_thread_.joinable()) process_thread_.join();
  running_ = false;
}

float StereoMoireGrabber::getFramesPerSecond() const {
  if (!running_) return 0.0f;
  std::lock_guard<std::mutex> lock(fps_mutex_);
  return static_cast<float>(frequency_.getFrequency());
}

void StereoMoireGrabber::fail(const std::string& what) {
  stop_requested_ = true;
  queue_.stop();
  if (sig_error_->num_slots() > 0) (*sig_error_)(what);
}

void StereoMoireGrabber::captureLoop() {
  capture_id_ = std::this_thread::get_id();
  try {
    while (!stop_requested_) {
      auto frame = std::make_shared<StereoFrame>();
      bool ok;
      {
        std::lock_guard<std::mutex> lock(source_mutex_);
        ok = source_->grab(*frame);
      }
      if (!ok) break;  // end of the stream
      ++captured_;
      if (!queue_.push(std::move(frame))) break;
    }
  } catch (const std::exception& e) {
    fail(source_->name() + ": " + e.what());
  } catch (...) {
    fail(source_->name() + ": unknown error");
  }
  queue_.close();  // the reconstruction thread finishes what is queued, then ends
}

void StereoMoireGrabber::processLoop() {
  process_id_ = std::this_thread::get_id();
  StereoMoireReconstructor::Workspace ws;
  while (!stop_requested_) {
    auto frame = queue_.pop();
    if (!frame || stop_requested_) break;
    try {
      process(*frame, ws);
    } catch (const std::exception& e) {
      fail(std::string("reconstruction: ") + e.what());
      break;
    } catch (...) {
      fail("reconstruction: unknown error");
      break;
    }
  }
  running_ = false;
}

void StereoMoireGrabber::process(const FrameConstPtr& frame, StereoMoireReconstructor::Workspace& ws) {
  const bool xyz = num_slots<sig_cb_moire_point_cloud>() > 0;
  const bool xyzi = num_slots<sig_cb_moire_point_cloud_i>() > 0;
  const bool both = num_slots<sig_cb_moire_point_cloud_images>() > 0;
  if (num_slots<sig_cb_moire_images>() > 0) (*sig_images_)(frame);
  if (xyzi || both || xyz) {
    // One reconstruction serves every cloud signal.
    pcl::PointCloud<pcl::PointXYZI>::Ptr ci(new pcl::PointCloud<pcl::PointXYZI>);
    reconstructor_.reconstruct(*frame, *ci, ws);
    if (xyzi) (*sig_xyzi_)(ci);
    if (both) (*sig_xyzi_images_)(ci, frame);
    if (xyz) {
      pcl::PointCloud<pcl::PointXYZ>::Ptr c(new pcl::PointCloud<pcl::PointXYZ>);
      pcl::copyPointCloud(*ci, *c);
      (*sig_xyz_)(c);
    }
  }
  ++published_;
  std::lock_guard<std::mutex> lock(fps_mutex_);
  frequency_.event();
}

bool StereoMoireGrabber::trigger() {
  if (running_) return false;
  auto frame = std::make_shared<StereoFrame>();
  {
    std::lock_guard<std::mutex> lock(source_mutex_);
    if (!source_->grab(*frame)) return false;
  }
  ++captured_;
  process(frame, sync_ws_);
  return true;
}

bool StereoMoireGrabber::grabSingleCloud(pcl::PointCloud<pcl::PointXYZI>& cloud) {
  if (running_) return false;
  StereoFrame frame;
  {
    std::lock_guard<std::mutex> lock(source_mutex_);
    if (!source_->grab(frame)) return false;
  }
  ++captured_;
  reconstructor_.reconstruct(frame, cloud, sync_ws_);
  return true;
}

}  // namespace moire_pcl
