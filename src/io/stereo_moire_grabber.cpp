#include "moire_pcl/io/stereo_moire_grabber.h"

#include "moire_pcl/common/exceptions.h"

#include <atomic>
#include <deque>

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

// Clouds handed to slots are reused once no slot holds them any more: refilling an organized
// cloud then touches only the points of the previous and the current frame, not every pixel.
template <typename PointT>
class CloudPool {
 public:
  using Cloud = pcl::PointCloud<PointT>;
  typename Cloud::Ptr fill(const StereoReconstructor& rec, const std::vector<EdgeMatch>& matches,
                           const StereoFrame& frame) {
    Entry* e = nullptr;
    for (auto& x : entries_)
      if (x.cloud.use_count() == 1) {  // only the pool holds it
        // Pairs with the release in the last holder's shared_ptr destructor: its reads of the
        // cloud happen before our writes.
        std::atomic_thread_fence(std::memory_order_acquire);
        e = &x;
        break;
      }
    Entry fresh;
    if (!e) {
      if (entries_.size() < kMaxClouds) {
        entries_.push_back({typename Cloud::Ptr(new Cloud), {}});
        e = &entries_.back();
      } else {  // slots hold every pooled cloud: this one is theirs alone
        fresh.cloud.reset(new Cloud);
        e = &fresh;
      }
    }
    if (rec.organized()) updateOrganizedCloud(matches, rec.outputSize(), *e->cloud, e->written);
    else matchesToCloud(matches, rec.outputSize(), false, *e->cloud);
    setCloudHeader(frame, rec.frameId(), *e->cloud);
    return e->cloud;
  }

 private:
  struct Entry {
    typename Cloud::Ptr cloud;
    std::vector<int> written;  // grid indices the last frame set
  };
  static constexpr std::size_t kMaxClouds = 8;
  std::deque<Entry> entries_;
};
}  // namespace

struct StereoMoireGrabber::Output {
  explicit Output(const StereoReconstructor& rec) : ws(rec.createWorkspace()) {}
  std::unique_ptr<StereoReconstructor::Workspace> ws;
  CloudPool<pcl::PointXYZ> xyz;
  CloudPool<pcl::PointXYZI> xyzi;
  std::atomic<std::thread::id> owner{};  // sync output: the thread inside trigger()
};

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source) : StereoMoireGrabber(std::move(source), Params()) {}

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source, const Params& params)
    : source_(checked(std::move(source))),
      params_(params),
      reconstructor_(StereoReconstructor::create(source_->rig(), params.reconstruction)),
      queue_(params.queue_capacity, blocking(params, *source_)),
      async_out_(std::make_unique<Output>(*reconstructor_)),
      sync_out_(std::make_unique<Output>(*reconstructor_)) {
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

bool StereoMoireGrabber::onOwnThread() const {
  const auto self = std::this_thread::get_id();
  return self == capture_id_.load() || self == process_id_.load();
}

void StereoMoireGrabber::start() {
  if (onOwnThread()) throw StateError("StereoMoireGrabber::start() called from one of its own slots");
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  if (running_ && !stop_requested_) return;
  // A run that ended by itself (end of stream, error, stop() from a slot) still has its threads
  // to join; they end without waiting on anything, so this returns.
  if (capture_thread_.joinable()) capture_thread_.join();
  if (process_thread_.joinable()) process_thread_.join();
  dropped_before_ += queue_.dropped();
  queue_.reset();
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    source_error_.clear();
  }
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
  // A slot may call stop() on one of our own threads: there it only asks the threads to end
  // (they do by themselves; joining or locking here could deadlock against start() or stop()).
  if (onOwnThread()) {
    stop_requested_ = true;
    queue_.stop();
    return;
  }
  // From outside, the request is made under the lifecycle lock, so that a start() running
  // concurrently cannot clear it again before this call joins the threads it asked to end.
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  stop_requested_ = true;
  queue_.stop();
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
  try {
    if (sig_error_->num_slots() > 0) (*sig_error_)(what);
  } catch (...) {  // an error slot that throws must not terminate the process from our thread
  }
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
    std::lock_guard<std::mutex> lock(error_mutex_);
    source_error_ = source_->name() + ": " + e.what();
  } catch (...) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    source_error_ = source_->name() + ": unknown error";
  }
  // The reconstruction thread publishes what is queued, then (after an error) signals it.
  queue_.close();
  capture_id_ = std::thread::id();
}

void StereoMoireGrabber::processLoop() {
  process_id_ = std::this_thread::get_id();
  while (!stop_requested_) {
    auto frame = queue_.pop();
    if (!frame || stop_requested_) break;
    try {
      process(*frame, *async_out_);
    } catch (const std::exception& e) {
      fail(std::string("reconstruction: ") + e.what());
      break;
    } catch (...) {
      fail("reconstruction: unknown error");
      break;
    }
  }
  std::string source_error;
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    source_error.swap(source_error_);
  }
  if (!source_error.empty() && !stop_requested_) fail(source_error);
  running_ = false;
  process_id_ = std::thread::id();
}

void StereoMoireGrabber::process(const FrameConstPtr& frame, Output& out) {
  const bool xyz = num_slots<sig_cb_moire_point_cloud>() > 0;
  const bool xyzi = num_slots<sig_cb_moire_point_cloud_i>() > 0;
  const bool both = num_slots<sig_cb_moire_point_cloud_images>() > 0;
  if (num_slots<sig_cb_moire_images>() > 0) (*sig_images_)(frame);
  if (xyzi || both || xyz) {
    // One reconstruction serves every cloud signal; each cloud is written from the matches.
    reconstructor_->compute(*frame, *out.ws);
    const auto& matches = out.ws->matches();
    if (xyzi || both) {
      const pcl::PointCloud<pcl::PointXYZI>::ConstPtr ci = out.xyzi.fill(*reconstructor_, matches, *frame);
      if (xyzi) (*sig_xyzi_)(ci);
      if (both) (*sig_xyzi_images_)(ci, frame);
    }
    if (xyz) {
      const pcl::PointCloud<pcl::PointXYZ>::ConstPtr c = out.xyz.fill(*reconstructor_, matches, *frame);
      (*sig_xyz_)(c);
    }
  }
  ++published_;
  std::lock_guard<std::mutex> lock(fps_mutex_);
  frequency_.event();
}

namespace {
// Marks the synchronous output as used by this thread for the scope of a trigger() call.
class SyncScope {
 public:
  explicit SyncScope(std::atomic<std::thread::id>& owner) : owner_(owner) { owner_ = std::this_thread::get_id(); }
  ~SyncScope() { owner_ = std::thread::id(); }

 private:
  std::atomic<std::thread::id>& owner_;
};
}  // namespace

bool StereoMoireGrabber::trigger() {
  if (running_) return false;
  // A slot that triggers again would wait for itself.
  if (sync_out_->owner.load() == std::this_thread::get_id())
    throw StateError("StereoMoireGrabber::trigger() called from one of its own slots");
  std::lock_guard<std::mutex> lock(sync_mutex_);
  SyncScope scope(sync_out_->owner);
  auto frame = std::make_shared<StereoFrame>();
  {
    std::lock_guard<std::mutex> source_lock(source_mutex_);
    if (!source_->grab(*frame)) return false;
  }
  ++captured_;
  process(frame, *sync_out_);
  return true;
}

bool StereoMoireGrabber::grabSingleCloud(pcl::PointCloud<pcl::PointXYZI>& cloud) {
  if (running_) return false;
  if (sync_out_->owner.load() == std::this_thread::get_id())
    throw StateError("StereoMoireGrabber::grabSingleCloud() called from one of its own slots");
  std::lock_guard<std::mutex> lock(sync_mutex_);
  StereoFrame frame;
  {
    std::lock_guard<std::mutex> source_lock(source_mutex_);
    if (!source_->grab(frame)) return false;
  }
  ++captured_;
  reconstructor_->reconstruct(frame, cloud, *sync_out_->ws);
  return true;
}

}  // namespace moire_pcl
