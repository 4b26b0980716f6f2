#pragma once
/// \file The reconstruction as a pcl::Grabber: any FrameSource in, point clouds out.
///
///   auto grabber = std::make_shared<moire_pcl::StereoMoireGrabber>(source);
///   grabber->connect<moire_pcl::StereoMoireGrabber::sig_cb_moire_point_cloud_i>(
///       [](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cloud) { ... });
///   grabber->start();  ...  grabber->stop();
///
/// The rig decides the reconstruction (StereoReconstructor::create): stereo-moire with a calibrated
/// projector, cameras-only stripe stereo without one. Capture and reconstruction run on their own
/// threads (one reconstruction thread, or Params::workers of them) with a bounded latest-only
/// queue between them (live sources drop the oldest frame and count it; recorded sources wait).
/// Callbacks are called on a reconstruction thread (or, for trigger(), on the caller's), in frame
/// order, never on two threads at once; a frame's images signal comes just before its clouds,
/// once it is reconstructed. Slots may be connected at any time
/// from any thread, also while running (GrabberBase::registerCallback). Work is done only for
/// signals that have slots. Clouds come from a small pool: a cloud goes back to it when the last
/// ConstPtr to it is released (so a std::weak_ptr to it expires then, as for any shared_ptr), and
/// a slot may keep a ConstPtr as long as it likes, also after the grabber is gone. Do not destroy
/// the grabber from one of its own slots (its threads cannot join themselves). An exception in
/// the source reaches the error signals after the frames captured before it were published; one
/// in the reconstruction in its frame's turn (after the earlier frames, and that frame's images;
/// later frames already reconstructed are not published); either stops the grabber and never terminates the
/// process. stop() and the destructor join the run's threads, also with slots still connected.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/io/frame_source.h"
#include "moire_pcl/grabber/grabber_base.h"
#include "moire_pcl/grabber/latest_queue.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include <pcl/common/time.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace moire_pcl {

class StereoMoireGrabber : public GrabberBase {
 public:
  using Ptr = std::shared_ptr<StereoMoireGrabber>;
  using ConstPtr = std::shared_ptr<const StereoMoireGrabber>;
  using FrameConstPtr = std::shared_ptr<const StereoFrame>;
  // Signals (PCL style: register with registerCallback<sig>(std::function) or connect<sig>(lambda)).
  // The error that stopped a run: sig_cb_moire_exception (typed, from GrabberBase), then its
  // message, prefixed with where it happened ("reconstruction: ", the source's name).
  using sig_cb_moire_error = void(const std::string&);
  using sig_cb_moire_point_cloud = void(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&);
  using sig_cb_moire_point_cloud_i = void(const pcl::PointCloud<pcl::PointXYZI>::ConstPtr&);
  using sig_cb_moire_images = void(const FrameConstPtr&);
  using sig_cb_moire_point_cloud_images = void(const pcl::PointCloud<pcl::PointXYZI>::ConstPtr&, const FrameConstPtr&);

  struct Params {
    StereoReconstructor::Params reconstruction;
    std::size_t queue_capacity = 2;  ///< frames between capture and reconstruction
    /// Reconstruction threads (1-8). With more than one, consecutive frames are reconstructed at
    /// the same time, each with its own workspace, and published in frame order, one at a time:
    /// slots still never run on two threads at once, but on whichever of them publishes. Each
    /// worker keeps its own workspace and cloud pools (memory grows with the count).
    std::size_t workers = 1;
    /// Never drop frames (the capture thread waits for the reconstruction); default: drop for
    /// live sources, wait for recorded ones.
    enum class Drop { Auto, Never, Oldest } drop = Drop::Auto;
  };

  /// Throws ParameterError for a null source; RigError/ParameterError from the reconstructor.
  explicit StereoMoireGrabber(FrameSource::Ptr source);
  StereoMoireGrabber(FrameSource::Ptr source, const Params& params);
  ~StereoMoireGrabber() noexcept override;

  std::string getName() const override { return "StereoMoireGrabber"; }
  /// Measured rate of published frames while running; 0 when stopped (trigger mode).
  float getFramesPerSecond() const override;

  /// Synchronous: takes the next frame from the source, reconstructs it and calls the connected
  /// slots before returning. False at the end of the stream, or while running (checked under the
  /// lifecycle lock: a concurrent start() waits until this call has published). Errors are thrown
  /// (typed, as the source and reconstruction throw them), not signalled. Thread-safe; StateError
  /// when called from one of its own slots; start() from such a slot is a StateError too.
  bool trigger();
  /// Synchronous, without signals: the next frame's cloud. False at the end of the stream or
  /// while running. Thread-safe.
  bool grabSingleCloud(pcl::PointCloud<pcl::PointXYZI>& cloud);

  std::size_t framesCaptured() const { return captured_.load(); }
  std::size_t framesPublished() const { return published_.load(); }
  std::size_t getDroppedFrameCount() const { return queue_.dropped() + dropped_before_.load(); }
  const StereoReconstructor& reconstructor() const { return *reconstructor_; }
  const FrameSource& source() const { return *source_; }

 protected:
  void prepareRun() override;
  void launchRun() override;
  void requestStop() override;

 private:
  void captureLoop();
  void processLoop(std::size_t worker);
  struct Output;  // a workspace and cloud pools: one per worker, one for trigger()
  struct Clouds;  // one frame's clouds, ready to publish
  Clouds reconstruct(const FrameConstPtr& frame, Output& out);
  void publish(const FrameConstPtr& frame, const Clouds& clouds);

  FrameSource::Ptr source_;
  Params params_;
  StereoReconstructor::ConstPtr reconstructor_;
  LatestQueue<FrameConstPtr> queue_;
  std::vector<std::unique_ptr<Output>> async_out_;  // one per worker
  std::unique_ptr<Output> sync_out_;
  // Frame order across workers: a ticket per frame taken from the queue (under pop_mutex_, so
  // tickets follow the queue's order), published when `published_ticket_` reaches it.
  std::mutex pop_mutex_;
  std::uint64_t next_ticket_ = 0;
  std::mutex publish_mutex_;
  std::condition_variable publish_turn_;
  std::uint64_t published_ticket_ = 0;
  std::atomic<std::size_t> active_workers_{0};
  std::mutex source_mutex_;     // one reader of the source at a time
  std::mutex error_mutex_;
  std::exception_ptr source_error_;  // the capture thread's, published after the queue drained
  std::atomic<std::size_t> captured_{0}, published_{0}, dropped_before_{0};
  mutable std::mutex fps_mutex_;
  pcl::EventFrequency frequency_;

  boost::signals2::signal<sig_cb_moire_point_cloud>* sig_xyz_;
  boost::signals2::signal<sig_cb_moire_point_cloud_i>* sig_xyzi_;
  boost::signals2::signal<sig_cb_moire_images>* sig_images_;
  boost::signals2::signal<sig_cb_moire_point_cloud_images>* sig_xyzi_images_;
};

}  // namespace moire_pcl
