// ClosableQueue: a FIFO between threads that can be closed (the DDS front end's hand-over to its
// committer).
#pragma once

#include <deque>
#include <optional>
#include <utility>

#include "cdkf/mutex.h"

namespace cdkf::server {

// A FIFO between threads that can be closed: Pop waits for an item and returns nullopt once the
// queue is closed and drained.
template <typename T>
class ClosableQueue {
 public:
  void Push(T item) EXCLUDES(mu_) {
    MutexLock l(&mu_);
    items_.push_back(std::move(item));
    cv_.NotifyOne();
  }
  std::optional<T> Pop() EXCLUDES(mu_) {
    MutexLock l(&mu_);
    while (!closed_ && items_.empty()) cv_.Wait(&mu_);
    if (items_.empty()) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    return item;
  }
  void Close() EXCLUDES(mu_) {
    MutexLock l(&mu_);
    closed_ = true;
    cv_.NotifyAll();
  }

 private:
  Mutex mu_;
  CondVar cv_;
  std::deque<T> items_ GUARDED_BY(mu_);
  bool closed_ GUARDED_BY(mu_) = false;
};

}  // namespace cdkf::server
