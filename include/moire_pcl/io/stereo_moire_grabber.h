#pragma once
/// \file The reconstruction as a pcl::Grabber: any FrameSource in, point clouds out.
///
///   auto grabber = std::make_shared<moire_pcl::StereoMoireGrabber>(source);
///   grabber->connect<moire_pcl::StereoMoireGrabber::sig_cb_moire_point_cloud_i>(
///       [](const pcl::PointCloud<pcl::PointXYZI>::ConstPtr& cloud) { ... });
///   grabber->start();  ...  grabber->stop();
///
/// The rig decides the reconstruction (StereoReconstructor::create): stereo-moire with a calibrated
/// projector, cameras-only stripe stereo without one. Capture and reconstruction run on two
/// threads with a bounded latest-only queue between them (live sources drop the oldest frame and
/// count it; recorded sources wait). Callbacks are called on the reconstruction thread (or, for
/// trigger(), on the caller's). Work is done only for signals that have slots. Clouds come from a
/// small pool and are reused once no slot holds them any more, so a slot may keep a ConstPtr as
/// long as it likes (a std::weak_ptr does not count as holding). Do not destroy the grabber
/// from one of its own slots (its threads cannot join themselves). An exception in the source reaches the error signal after the frames
/// captured before it were published; one in the reconstruction reaches it at once; either
/// stops the grabber and never terminates the process. stop() and the destructor join both
/// threads, also with slots still connected.
#include "moire_pcl/common/stereo_frame.h"
#include "moire_pcl/io/frame_source.h"
#include "moire_pcl/io/latest_queue.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include <pcl/common/time.h>
#include <pcl/io/grabber.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace moire_pcl {

class StereoMoireGrabber : public pcl::Grabber {
 public:
  using Ptr = std::shared_ptr<StereoMoireGrabber>;
  using FrameConstPtr = std::shared_ptr<const StereoFrame>;
  // Signals (PCL style: register with registerCallback<sig>(std::function) or connect<sig>(lambda)).
  using sig_cb_moire_point_cloud = void(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr&);
  using sig_cb_moire_point_cloud_i = void(const pcl::PointCloud<pcl::PointXYZI>::ConstPtr&);
  using sig_cb_moire_images = void(const FrameConstPtr&);
  using sig_cb_moire_point_cloud_images = void(const pcl::PointCloud<pcl::PointXYZI>::ConstPtr&, const FrameConstPtr&);
  using sig_cb_moire_error = void(const std::string&);

  struct Params {
    StereoReconstructor::Params reconstruction;
    std::size_t queue_capacity = 2;  ///< frames between capture and reconstruction
    /// Never drop frames (the capture thread waits for the reconstruction); default: drop for
    /// live sources, wait for recorded ones.
    enum class Drop { Auto, Never, Oldest } drop = Drop::Auto;
  };

  /// Throws ParameterError for a null source; RigError/ParameterError from the reconstructor.
  explicit StereoMoireGrabber(FrameSource::Ptr source);
  StereoMoireGrabber(FrameSource::Ptr source, const Params& params);
  ~StereoMoireGrabber() noexcept override;

  /// Starts capture and reconstruction; also restarts a run that ended by itself or was stopped
  /// from a slot. Throws StateError when called from a slot of this grabber.
  void start() override;
  void stop() override;
  bool isRunning() const override { return running_.load(); }
  std::string getName() const override { return "StereoMoireGrabber"; }
  /// Measured rate of published frames while running; 0 when stopped (trigger mode).
  float getFramesPerSecond() const override;

  /// Synchronous: takes the next frame from the source, reconstructs it and calls the connected
  /// slots before returning. False at the end of the stream, or while running. Errors are thrown
  /// (typed, as the source and reconstruction throw them), not signalled. Thread-safe; StateError
  /// when called from one of its own slots.
  bool trigger();
  /// Synchronous, without signals: the next frame's cloud. False at the end of the stream or
  /// while running. Thread-safe.
  bool grabSingleCloud(pcl::PointCloud<pcl::PointXYZI>& cloud);

  /// Wraps any callable in the std::function registerCallback needs (PCL #3079).
  template <typename Sig, typename F>
  boost::signals2::connection connect(F&& f) {
    return registerCallback<Sig>(std::function<Sig>(std::forward<F>(f)));
  }

  std::size_t framesCaptured() const { return captured_.load(); }
  std::size_t framesPublished() const { return published_.load(); }
  std::size_t getDroppedFrameCount() const { return queue_.dropped() + dropped_before_.load(); }
  const StereoReconstructor& reconstructor() const { return *reconstructor_; }
  const FrameSource& source() const { return *source_; }

 private:
  void captureLoop();
  void processLoop();
  struct Output;  // a workspace and cloud pools: one for the thread, one for trigger()
  void process(const FrameConstPtr& frame, Output& out);
  void fail(const std::string& what);
  bool onOwnThread() const;

  FrameSource::Ptr source_;
  Params params_;
  StereoReconstructor::ConstPtr reconstructor_;
  LatestQueue<FrameConstPtr> queue_;
  std::unique_ptr<Output> async_out_, sync_out_;
  std::mutex source_mutex_;     // one reader of the source at a time
  std::mutex lifecycle_mutex_;  // start() / stop() from outside our threads
  std::mutex sync_mutex_;       // trigger() / grabSingleCloud()
  std::mutex error_mutex_;
  std::string source_error_;    // the capture thread's, published after the queue drained
  std::thread capture_thread_, process_thread_;
  std::atomic<std::thread::id> capture_id_{}, process_id_{};
  std::atomic<bool> running_{false}, stop_requested_{false};
  std::atomic<std::size_t> captured_{0}, published_{0}, dropped_before_{0};
  mutable std::mutex fps_mutex_;
  pcl::EventFrequency frequency_;

  boost::signals2::signal<sig_cb_moire_point_cloud>* sig_xyz_;
  boost::signals2::signal<sig_cb_moire_point_cloud_i>* sig_xyzi_;
  boost::signals2::signal<sig_cb_moire_images>* sig_images_;
  boost::signals2::signal<sig_cb_moire_point_cloud_images>* sig_xyzi_images_;
  boost::signals2::signal<sig_cb_moire_error>* sig_error_;
};

}  // namespace moire_pcl
