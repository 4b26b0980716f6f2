#pragma once
/// \file A bounded queue between a producer and a consumer thread. Live sources never wait:
/// when the queue is full the oldest item is dropped and counted (latency does not build up).
/// Recorded sources may block instead, so that no frame is lost.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>

namespace moire_pcl {

template <typename T>
class LatestQueue {
 public:
  explicit LatestQueue(std::size_t capacity = 2, bool block_when_full = false)
      : capacity_(capacity ? capacity : 1), block_(block_when_full) {}

  /// Adds an item; drops the oldest when full (or waits, in blocking mode). False once stopped.
  bool push(T item) {
    std::unique_lock<std::mutex> lock(m_);
    if (block_) not_full_.wait(lock, [&] { return stopped_ || q_.size() < capacity_; });
    if (stopped_) return false;
    if (q_.size() >= capacity_) {
      q_.pop_front();
      ++dropped_;
    }
    q_.push_back(std::move(item));
    not_empty_.notify_one();
    return true;
  }

  /// Waits for an item; empty once stopped and drained (or, with `drain = false`, once stopped).
  std::optional<T> pop(bool drain = true) {
    std::unique_lock<std::mutex> lock(m_);
    not_empty_.wait(lock, [&] { return stopped_ || closed_ || !q_.empty(); });
    if (q_.empty() || (stopped_ && !drain)) return std::nullopt;
    T item = std::move(q_.front());
    q_.pop_front();
    not_full_.notify_one();
    return item;
  }

  /// No more items will come; pop() returns what is left, then nothing.
  void close() {
    std::lock_guard<std::mutex> lock(m_);
    closed_ = true;
    not_empty_.notify_all();
  }
  /// Wakes every waiter; push() fails and pop() returns nothing from now on.
  void stop() {
    std::lock_guard<std::mutex> lock(m_);
    stopped_ = true;
    q_.clear();
    not_empty_.notify_all();
    not_full_.notify_all();
  }
  /// Empties the queue and makes it usable again.
  void reset() {
    std::lock_guard<std::mutex> lock(m_);
    q_.clear();
    stopped_ = closed_ = false;
    dropped_ = 0;
  }

  std::size_t dropped() const {
    std::lock_guard<std::mutex> lock(m_);
    return dropped_;
  }
  std::size_t size() const {
    std::lock_guard<std::mutex> lock(m_);
    return q_.size();
  }

 private:
  mutable std::mutex m_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> q_;
  std::size_t capacity_;
  bool block_;
  bool stopped_ = false, closed_ = false;
  std::size_t dropped_ = 0;
};

}  // namespace moire_pcl
