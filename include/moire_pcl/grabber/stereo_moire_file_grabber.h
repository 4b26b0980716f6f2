#pragma once
/// \file Recorded frames as a pcl::FileGrabber: a dataset folder (io/dataset.h) in, the same
/// reconstruction as the live grabber out. Follows pcl::PCDGrabber: constructed with
/// (folder, frames_per_second = 0, repeat = false); fps == 0 is trigger mode, where start() and
/// trigger() each publish the next frame synchronously; fps > 0 plays back on a thread. Slots may
/// be connected at any time from any thread (GrabberBase::registerCallback).
#include "moire_pcl/common/precompile.h"  // PCL_NO_PRECOMPILE -> MOIRE_PCL_NO_PRECOMPILE
#include "moire_pcl/io/dataset.h"
#include "moire_pcl/grabber/grabber_base.h"
#include "moire_pcl/reconstruction/stereo_reconstructor.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/file_grabber.h>
#include <pcl/point_cloud.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace moire_pcl {

/// The non-template part: playback, position, file names and time stamps.
/// A broken frame during playback ends it on sig_cb_moire_exception (typed); trigger() throws
/// instead. There is no string error signal: it would be the file-name signal's type.
class StereoMoireFileGrabberBase : public GrabberBase {
 public:
  using Ptr = std::shared_ptr<StereoMoireFileGrabberBase>;
  using ConstPtr = std::shared_ptr<const StereoMoireFileGrabberBase>;
  using sig_cb_moire_file_name = void(const std::string&);  ///< left image of the frame published

  StereoMoireFileGrabberBase(const std::string& dataset_dir, float frames_per_second, bool repeat,
                             const StereoReconstructor::Params& params);
  ~StereoMoireFileGrabberBase() noexcept override;

  /// Playback (fps > 0) as GrabberBase::start(); in trigger mode publishes the next frame.
  void start() override;
  std::string getName() const override { return "StereoMoireFileGrabber"; }
  /// The playback rate while running; 0 in trigger mode or when stopped.
  float getFramesPerSecond() const override { return isRunning() && fps_ > 0 ? fps_ : 0.0f; }

  /// Publishes the next frame now (after the last: the first again if repeat is on, else
  /// nothing). Synchronous; publications are serialised (with playback too) and a slot may call
  /// trigger() or rewind() itself. Returns false when nothing was published.
  bool trigger();
  void rewind();
  bool isRepeatOn() const { return repeat_; }
  std::size_t numFrames() const { return source_.size(); }
  bool atLastFrame() const { return next_ + 1 >= source_.size(); }
  std::size_t currentIndex() const { return next_; }
  std::uint64_t getTimestampAtIndex(std::size_t idx) const { return source_.entry(idx).stamp_us; }
  std::string getLeftFileNameAtIndex(std::size_t idx) const;
  /// PCDGrabber-style access to frame `idx` as a PCLPointCloud2 (PointXYZI fields, metres).
  bool getCloudAt(std::size_t idx, pcl::PCLPointCloud2& blob, Eigen::Vector4f& origin,
                  Eigen::Quaternionf& orientation) const;
  const ImageSequenceSource& dataset() const { return source_; }
  const StereoReconstructor& reconstructor() const { return *reconstructor_; }

 protected:
  /// Reconstructs and publishes frame `idx` on the typed signal (implemented by the template).
  virtual void publish(std::size_t idx) = 0;
  /// Frame `idx` reconstructed into `cloud` (re-entrant: each concurrent call takes its own
  /// workspace from a pool, and gives it back for the next frame).
  template <typename PointT>
  void cloudAt(std::size_t idx, pcl::PointCloud<PointT>& cloud) const;
  void launchRun() override;

  ImageSequenceSource source_;
  StereoReconstructor::ConstPtr reconstructor_;
  boost::signals2::signal<sig_cb_moire_file_name>* sig_file_name_;

 private:
  using Workspace = StereoReconstructor::Workspace;
  std::unique_ptr<Workspace> takeWorkspace() const;
  void returnWorkspace(std::unique_ptr<Workspace> ws) const;
  void playLoop();
  bool publishNext();
  float fps_;
  bool repeat_;
  std::atomic<std::size_t> next_{0};
  std::recursive_mutex mutex_;  // one publication at a time (trigger, playback, a slot's trigger)
  mutable std::mutex workspace_mutex_;
  mutable std::vector<std::unique_ptr<Workspace>> workspaces_;  // idle ones
};

/// Typed part: the cloud signal and indexed access (operator[] reconstructs frame idx).
template <typename PointT>
class StereoMoireFileGrabber : public StereoMoireFileGrabberBase, public pcl::FileGrabber<PointT> {
 public:
  using Ptr = std::shared_ptr<StereoMoireFileGrabber>;
  using ConstPtr = std::shared_ptr<const StereoMoireFileGrabber>;
  using sig_cb_moire_file_cloud = void(const typename pcl::PointCloud<PointT>::ConstPtr&);

  explicit StereoMoireFileGrabber(const std::string& dataset_dir, float frames_per_second = 0, bool repeat = false);
  StereoMoireFileGrabber(const std::string& dataset_dir, float frames_per_second, bool repeat,
                         const StereoReconstructor::Params& params);
  ~StereoMoireFileGrabber() noexcept override { stop(); }

  const typename pcl::PointCloud<PointT>::ConstPtr operator[](std::size_t idx) const override;
  std::size_t size() const override { return numFrames(); }

  using StereoMoireFileGrabberBase::connect;  // connect<Sig>(f) for the other signals
  /// The cloud signal's slot.
  template <typename F>
  boost::signals2::connection connect(F&& f) {
    return this->template registerCallback<sig_cb_moire_file_cloud>(std::function<sig_cb_moire_file_cloud>(std::forward<F>(f)));
  }

 protected:
  void publish(std::size_t idx) override;

 private:
  boost::signals2::signal<sig_cb_moire_file_cloud>* sig_cloud_;
};

}  // namespace moire_pcl

#ifdef MOIRE_PCL_NO_PRECOMPILE  // or PCL_NO_PRECOMPILE: common/precompile.h
#include "moire_pcl/grabber/impl/stereo_moire_file_grabber.hpp"
#endif
