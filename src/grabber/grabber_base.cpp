#include "moire_pcl/grabber/grabber_base.h"

#include "moire_pcl/common/exceptions.h"

namespace moire_pcl {

GrabberBase::GrabberBase(bool string_error_signal) {
  if (string_error_signal) sig_error_ = createSignal<void(const std::string&)>();
  sig_exception_ = createSignal<sig_cb_moire_exception>();
}

GrabberBase::~GrabberBase() noexcept {
  // The derived grabber's destructor has stopped the run (its threads use its members); this
  // only covers a thread that outlived a failed start().
  for (auto& t : threads_)
    if (t.joinable()) t.join();
}

bool GrabberBase::onOwnThread() const {
  const auto self = std::this_thread::get_id();
  for (const auto& id : thread_ids_)
    if (id.load() == self) return true;
  return false;
}

void GrabberBase::joinThreads() {
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
}

void GrabberBase::spawn(std::function<void()> body) {
  const std::size_t k = threads_.size();
  if (k >= kMaxThreads) throw StateError(getName() + ": too many threads for one run");
  threads_.emplace_back([this, k, body = std::move(body)] {
    thread_ids_[k] = std::this_thread::get_id();
    body();
    thread_ids_[k] = std::thread::id();
  });
}

void GrabberBase::start() {
  if (onOwnThread() || inSyncCall()) throw StateError(getName() + "::start() called from one of its own slots");
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  if (running_ && !stop_requested_) return;
  // A run that ended by itself (end of stream, error, stop() from a slot) still has its threads
  // to join; they end without waiting on anything, so this returns.
  joinThreads();
  stop_requested_ = false;
  prepareRun();
  running_ = true;
  try {
    launchRun();
  } catch (...) {  // a thread could not be started: end what did start, leave the grabber stopped
    stop_requested_ = true;
    requestStop();
    joinThreads();
    running_ = false;
    throw;
  }
}

void GrabberBase::stop() {
  // From a slot of the run: only ask (joining or locking here could deadlock against a start()
  // or stop() from outside that is joining this very thread).
  if (onOwnThread()) {
    stop_requested_ = true;
    requestStop();
    return;
  }
  // From a slot of trigger(): that call holds the lifecycle lock and no run is going.
  if (inSyncCall()) return;
  // The request is made under the lifecycle lock, so that a concurrent start() cannot clear it
  // again before this call has joined the threads it asked to end.
  std::lock_guard<std::mutex> lifecycle(lifecycle_mutex_);
  stop_requested_ = true;
  requestStop();
  joinThreads();
  running_ = false;
}

void GrabberBase::signalError(const std::exception_ptr& error, const std::string& where) {
  std::string what = "unknown error";
  try {
    std::rethrow_exception(error);
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
  }
  try {
    if (sig_error_ && sig_error_->num_slots() > 0) (*sig_error_)(where + what);
  } catch (...) {  // an error slot that throws must not terminate the process from our thread
  }
  try {
    if (sig_exception_->num_slots() > 0) (*sig_exception_)(error);
  } catch (...) {
  }
}

GrabberBase::SyncCall::SyncCall(GrabberBase& g, const char* what) : g_(g), lock_(g.lifecycle_mutex_, std::defer_lock) {
  if (g_.onOwnThread()) return;  // a slot of the run: the run is going (and stop() may be joining us)
  if (g_.inSyncCall()) throw StateError(g_.getName() + "::" + what + " called from one of its own slots");
  lock_.lock();
  if (g_.running_) {
    lock_.unlock();
    return;
  }
  g_.sync_owner_ = std::this_thread::get_id();
}

GrabberBase::SyncCall::~SyncCall() {
  if (lock_.owns_lock()) g_.sync_owner_ = std::thread::id();
}

}  // namespace moire_pcl
