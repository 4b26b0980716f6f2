#include "moire_pcl/grabber/stereo_moire_grabber.h"

#include "moire_pcl/common/exceptions.h"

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

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source) : StereoMoireGrabber(std::move(source), Params()) {}

StereoMoireGrabber::StereoMoireGrabber(FrameSource::Ptr source, const Params& params)
    : GrabberBase(/*string_error_signal=*/true),
      source_(checked(std::move(source))),
      params_(params),
      reconstructor_(StereoReconstructor::create(source_->rig(), params.reconstruction)),
      queue_(params.queue_capacity, blocking(params, *source_)),
      async_out_(std::make_unique<Output>(*reconstructor_)),
      sync_out_(std::make_unique<Output>(*reconstructor_)) {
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
  {
    std::lock_guard<std::mutex> lock(error_mutex_);
    source_error_ = nullptr;
  }
  std::lock_guard<std::mutex> lock(fps_mutex_);
  frequency_.reset();
}

void StereoMoireGrabber::launchRun() {
  spawn([this] { processLoop(); });
  spawn([this] { captureLoop(); });
}

void StereoMoireGrabber::requestStop() { queue_.stop(); }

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

void StereoMoireGrabber::processLoop() {
  while (!stopRequested()) {
    auto frame = queue_.pop();
    if (!frame || stopRequested()) break;
    try {
      process(*frame, *async_out_);
    } catch (...) {
      abortRun();
      signalError(std::current_exception(), "reconstruction: ");
      break;
    }
  }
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

bool StereoMoireGrabber::trigger() {
  const SyncCall call(*this, "trigger()");
  if (!call) return false;  // running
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
