#include "moire_pcl/grabber/stereo_moire_grabber.h"

#include "moire_pcl/common/exceptions.h"

#include <optional>
#include <string>
#include <vector>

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
// A cloud comes back through its shared_ptr's deleter, so each publication is a new shared_ptr
// and weak_ptrs to an earlier one have expired before the cloud is written again. The free list
// is shared with the deleters: a cloud a slot keeps may outlive the pool (it is then freed).
template <typename PointT>
class CloudPool {
 public:
  using Cloud = pcl::PointCloud<PointT>;
  CloudPool() : shared_(std::make_shared<Shared>()) {}
  ~CloudPool() {
    std::vector<std::unique_ptr<Entry>> free;
    std::lock_guard<std::mutex> lock(shared_->m);
    shared_->open = false;
    free.swap(shared_->free);
  }
  CloudPool(const CloudPool&) = delete;
  CloudPool& operator=(const CloudPool&) = delete;

  typename Cloud::Ptr fill(const StereoReconstructor& rec, const std::vector<EdgeMatch>& matches,
                           const StereoFrame& frame) {
    std::unique_ptr<Entry> e;
    {
      // The mutex orders the last holder's reads of the cloud (before its deleter) before our writes.
      std::lock_guard<std::mutex> lock(shared_->m);
      if (!shared_->free.empty()) {
        e = std::move(shared_->free.back());
        shared_->free.pop_back();
      }
    }
    if (!e) e = std::make_unique<Entry>();
    if (rec.organized()) updateOrganizedCloud(matches, rec.outputSize(), e->cloud, e->written);
    else matchesToCloud(matches, rec.outputSize(), false, e->cloud);
    setCloudHeader(frame, rec.frameId(), e->cloud);
    Entry* raw = e.release();
    return typename Cloud::Ptr(&raw->cloud, Recycle{shared_, raw});
  }

 private:
  struct Entry {
    Cloud cloud;
    std::vector<int> written;  // grid indices the last frame set
  };
  struct Shared {
    std::mutex m;
    std::vector<std::unique_ptr<Entry>> free;
    bool open = true;
  };
  static constexpr std::size_t kMaxFree = 8;
  struct Recycle {
    std::shared_ptr<Shared> shared;
    Entry* entry;
    void operator()(Cloud*) const {
      std::unique_ptr<Entry> e(entry);  // declared first: freed (if not kept) after the unlock
      std::lock_guard<std::mutex> lock(shared->m);
      if (shared->open && shared->free.size() < kMaxFree) shared->free.push_back(std::move(e));
    }
  };
  std::shared_ptr<Shared> shared_;
};
}  // namespace

struct StereoMoireGrabber::Output {
  explicit Output(const StereoReconstructor& rec) : ws(rec.createWorkspace()) {}
  std::unique_ptr<StereoReconstructor::Workspace> ws;
  CloudPool<pcl::PointXYZ> xyz;
  CloudPool<pcl::PointXYZI> xyzi;
};

struct StereoMoireGrabber::Clouds {
  pcl::PointCloud<pcl::PointXYZ>::ConstPtr xyz;
  pcl::PointCloud<pcl::PointXYZI>::ConstPtr xyzi;
  std::exception_ptr error;  // the reconstruction's, signalled in the frame's turn
};

namespace {
// Checked before the reconstructor is built (a bad count is reported first, and cheaply).
const StereoMoireGrabber::Params& checkedWorkers(const StereoMoireGrabber::Params& p) {
  if (p.workers < 1 || p.workers > 8)
    throw ParameterError("StereoMoireGrabber: workers must be 1 to 8, got " + std::to_string(p.workers));
  return p;
}
}  // namespace

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source) : StereoMoireGrabber(std::move(source), Params()) {}

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source, const Params& params)
    : GrabberBase(/*string_error_signal=*/true),
      source_(checked(std::move(source))),
      params_(checkedWorkers(params)),
      reconstructor_(StereoReconstructor::create(source_->rig(), params.reconstruction)),
      queue_(params.queue_capacity, blocking(params, *source_)),
      sync_out_(std::make_unique<Output>(*reconstructor_)) {
  for (std::size_t w = params_.workers; w > 0; --w) async_out_.push_back(std::make_unique<Output>(*reconstructor_));
  sig_xyz_ = createSignal<sig_cb_moire_point_cloud>();
  sig_xyzi_ = createSignal<sig_cb_moire_point_cloud_i>();
  sig_images_ = createSignal<sig_cb_moire_images>();
  sig_xyzi_images_ = createSignal<sig_cb_moire_point_cloud_images>();
}

StereoMoireGrabber::~StereoMoireGrabber() noexcept {
  try {
    stop();  // here, not in GrabberBase: the threads use this class's members
  } catch (...) {  // joining cannot really fail here; never throw from a destructor
  }
}

void StereoMoireGrabber::prepareRun() {
  dropped_before_ += queue_.dropped();
  queue_.reset();
  next_ticket_ = 0;
  {
    std::lock_guard<std::mutex> lock(publish_mutex_);
    published_ticket_ = 0;
  }
  active_workers_ = async_out_.size();
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    source_error_ = nullptr;
  }
  std::lock_guard<std::mutex> lock(fps_mutex_);
  frequency_.reset();
}

void StereoMoireGrabber::launchRun() {
  for (std::size_t w = 0; w < async_out_.size(); ++w) spawn([this, w] { processLoop(w); });
  spawn([this] { captureLoop(); });
}

void StereoMoireGrabber::requestStop() {
  queue_.stop();
  { std::lock_guard<std::mutex> lock(publish_mutex_); }  // a worker between its check and its wait sees the flag
  publish_turn_.notify_all();
}

float StereoMoireGrabber::getFramesPerSecond() const {
  if (!isRunning()) return 0.0f;
  std::lock_guard<std::mutex> lock(fps_mutex_);
  return static_cast<float>(frequency_.getFrequency());
}

void StereoMoireGrabber::captureLoop() {
  try {
    while (!stopRequested()) {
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
  } catch (...) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    source_error_ = std::current_exception();
  }
  // The reconstruction thread publishes what is queued, then (after an error) signals it.
  queue_.close();
}

void StereoMoireGrabber::processLoop(std::size_t worker) {
  Output& out = *async_out_[worker];
  while (!stopRequested()) {
    std::optional<FrameConstPtr> frame;
    std::uint64_t ticket;
    {
      std::lock_guard<std::mutex> lock(pop_mutex_);
      frame = queue_.pop();
      ticket = next_ticket_++;
    }
    if (!frame || stopRequested()) break;
    const Clouds clouds = reconstruct(*frame, out);
    {
      std::unique_lock<std::mutex> lock(publish_mutex_);
      publish_turn_.wait(lock, [&] { return published_ticket_ == ticket || stopRequested(); });
    }
    if (stopRequested()) break;
    // This frame's turn: the earlier ones are published, the later ones wait for it. Slots run
    // outside the lock (one may stop the grabber, which wakes the waiting workers).
    try {
      publish(*frame, clouds);
      if (clouds.error) std::rethrow_exception(clouds.error);
    } catch (...) {
      abortRun();
      signalError(std::current_exception(), "reconstruction: ");
      break;
    }
    {
      std::lock_guard<std::mutex> lock(publish_mutex_);
      ++published_ticket_;
    }
    publish_turn_.notify_all();
  }
  // The last worker out reports the source's error (after every queued frame was published) and
  // ends the run.
  if (--active_workers_ > 0) return;
  std::exception_ptr source_error;
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    std::swap(source_error, source_error_);
  }
  if (source_error && !stopRequested()) {
    abortRun();
    signalError(source_error, source_->name() + ": ");
  }
  endRun();
}

StereoMoireGrabber::Clouds StereoMoireGrabber::reconstruct(const FrameConstPtr& frame, Output& out) {
  Clouds c;
  const bool xyz = num_slots<sig_cb_moire_point_cloud>() > 0;
  const bool xyzi = num_slots<sig_cb_moire_point_cloud_i>() > 0 || num_slots<sig_cb_moire_point_cloud_images>() > 0;
  if (!xyz && !xyzi) return c;
  try {
    // One reconstruction serves every cloud signal; each cloud is written from the matches.
    reconstructor_->compute(*frame, *out.ws);
    const auto& matches = out.ws->matches();
    if (xyzi) c.xyzi = out.xyzi.fill(*reconstructor_, matches, *frame);
    if (xyz) c.xyz = out.xyz.fill(*reconstructor_, matches, *frame);
  } catch (...) {
    c.error = std::current_exception();
  }
  return c;
}

void StereoMoireGrabber::publish(const FrameConstPtr& frame, const Clouds& c) {
  if (num_slots<sig_cb_moire_images>() > 0) (*sig_images_)(frame);
  if (c.error) return;  // the caller reports it
  if (c.xyzi) {
    if (num_slots<sig_cb_moire_point_cloud_i>() > 0) (*sig_xyzi_)(c.xyzi);
    if (num_slots<sig_cb_moire_point_cloud_images>() > 0) (*sig_xyzi_images_)(c.xyzi, frame);
  }
  if (c.xyz) (*sig_xyz_)(c.xyz);
  ++published_;
  std::lock_guard<std::mutex> lock(fps_mutex_);
  frequency_.event();
}

bool StereoMoireGrabber::trigger() {
  const SyncCall call(*this, "trigger()");
  if (!call) return false;  // running
  auto frame = std::make_shared<StereoFrame>();
  {
    std::lock_guard<std::mutex> source_lock(source_mutex_);
    if (!source_->grab(*frame)) return false;
  }
  ++captured_;
  const Clouds clouds = reconstruct(frame, *sync_out_);
  publish(frame, clouds);
  if (clouds.error) std::rethrow_exception(clouds.error);
  return true;
}

bool StereoMoireGrabber::grabSingleCloud(pcl::PointCloud<pcl::PointXYZI>& cloud) {
  const SyncCall call(*this, "grabSingleCloud()");
  if (!call) return false;  // running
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
