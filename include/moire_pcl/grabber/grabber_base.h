#pragma once
/// \file What both grabbers share: the run lifecycle (start() / stop() from any thread, also from
/// a slot), callback registration that is safe while running, and the error signal.
#include <pcl/io/grabber.h>

#include <array>
#include <atomic>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace moire_pcl {

class GrabberBase : public pcl::Grabber {
 public:
  using Ptr = std::shared_ptr<GrabberBase>;
  using ConstPtr = std::shared_ptr<const GrabberBase>;
  /// The error that ended a run, typed (std::rethrow_exception; the library's are
  /// moire_pcl::Error subclasses, common/exceptions.h). Signalled once, on the run's thread.
  using sig_cb_moire_exception = void(const std::exception_ptr&);

  ~GrabberBase() noexcept override;

  /// pcl::Grabber::registerCallback, serialised: safe from any thread at any time, while running
  /// and from a slot too (slots registered while running see the frames reconstructed after the
  /// connection: with several workers, those already in flight may miss a new cloud slot). PCL's own is
  /// not thread-safe (it appends to plain containers) and not virtual: registration through a
  /// `pcl::Grabber&` bypasses this guard and must not race with another registration.
  template <typename T>
  boost::signals2::connection registerCallback(const std::function<T>& callback) {
    std::lock_guard<std::mutex> lock(callback_mutex_);
    return pcl::Grabber::registerCallback<T>(callback);
  }
  /// Wraps any callable in the std::function registerCallback needs (PCL #3079).
  template <typename Sig, typename F>
  boost::signals2::connection connect(F&& f) {
    return registerCallback<Sig>(std::function<Sig>(std::forward<F>(f)));
  }

  /// Starts a run; also restarts one that ended by itself or was stopped from a slot. Returns at
  /// once when already running. StateError when called from one of this grabber's slots.
  void start() override;
  /// Ends the run and joins its threads. From one of the run's own slots it only asks the threads
  /// to end (they cannot join themselves); start() or stop() from outside joins them later.
  void stop() override;
  bool isRunning() const override { return running_.load(); }

 protected:
  /// `string_error_signal`: also provide the error as its message on a `void(const std::string&)`
  /// signal (PCL keys signals by type, so a grabber with another string signal cannot have it).
  explicit GrabberBase(bool string_error_signal);

  // Hooks of a run. prepareRun() and launchRun() are called under the lifecycle lock with no
  // thread of the previous run left; requestStop() from any thread, possibly one of the run's.
  virtual void prepareRun() {}
  virtual void launchRun() = 0;  ///< starts the run's threads with spawn()
  virtual void requestStop() {}  ///< wakes the run's threads so that they see stopRequested()

  /// Starts one thread of the run (at most kMaxThreads); its slots count as "own" for start/stop.
  void spawn(std::function<void()> body);
  /// Called once by the run's last publishing thread to finish, after the last frame.
  void endRun() { running_ = false; }
  /// From the run's own threads: end the run (after an error), as stop() from a slot does.
  void abortRun() {
    stop_requested_ = true;
    requestStop();
  }
  bool stopRequested() const { return stop_requested_.load(); }
  /// True on one of the running threads.
  bool onOwnThread() const;

  /// Signals `error`, typed and (if provided) as `where` + its message; a slot that throws is
  /// ignored (our threads must not terminate the process).
  void signalError(const std::exception_ptr& error, const std::string& where = "");

  /// A synchronous publication (trigger()): holds the lifecycle lock, so that no run starts
  /// while it publishes and two of them never overlap. False (and no lock) while a run is going
  /// or on one of its threads. StateError when called from a slot of a synchronous publication
  /// (it would wait for itself).
  class SyncCall {
   public:
    SyncCall(GrabberBase& grabber, const char* what);
    ~SyncCall();
    SyncCall(const SyncCall&) = delete;
    SyncCall& operator=(const SyncCall&) = delete;
    explicit operator bool() const { return lock_.owns_lock(); }

   private:
    GrabberBase& g_;
    std::unique_lock<std::mutex> lock_;
  };

 private:
  static constexpr std::size_t kMaxThreads = 9;  // a capture thread and up to 8 workers
  bool inSyncCall() const { return sync_owner_.load() == std::this_thread::get_id(); }
  void joinThreads();

  std::mutex callback_mutex_;   // registerCallback
  std::mutex lifecycle_mutex_;  // start(), stop() from outside, synchronous publications
  std::vector<std::thread> threads_;
  std::array<std::atomic<std::thread::id>, kMaxThreads> thread_ids_{};
  std::atomic<std::thread::id> sync_owner_{};  // the thread inside a SyncCall
  std::atomic<bool> running_{false}, stop_requested_{false};
  boost::signals2::signal<void(const std::string&)>* sig_error_ = nullptr;
  boost::signals2::signal<sig_cb_moire_exception>* sig_exception_;
};

}  // namespace moire_pcl
