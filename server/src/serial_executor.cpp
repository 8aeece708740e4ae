#include "cdkf/server/serial_executor.h"

#include <pthread.h>

#include <algorithm>

namespace cdkf::server {

SerialExecutor::SerialExecutor(int threads, const std::string& name, int max_heavy)
    : max_heavy_(max_heavy <= 0 ? std::max(1, threads)
                                : std::min(max_heavy, std::max(1, threads))) {
  for (int i = 0; i < std::max(1, threads); ++i) {
    threads_.emplace_back([this, thread_name = name + "-" + std::to_string(i + 1)] {
      (void)pthread_setname_np(pthread_self(), thread_name.substr(0, 15).c_str());
      Work();
    });
  }
}

SerialExecutor::~SerialExecutor() { Shutdown(); }

bool SerialExecutor::Submit(int64_t key, Job job, Weight weight) {
  MutexLock l(&mu_);
  if (stopping_) return false;
  std::deque<Item>& q = pending_[key];
  const bool idle = q.empty() && !busy_.count(key);
  q.push_back(Item{std::move(job), weight});
  if (idle) {
    // One thread per key made ready: waking them all costs a futex wake and a context switch per
    // idle thread and job, for threads that find nothing to do.
    ready_.push_back(key);
    work_.NotifyOne();
  }
  return true;
}

void SerialExecutor::Shutdown() {
  {
    MutexLock l(&mu_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
    work_.NotifyAll();
  }
  for (std::thread& t : threads_) t.join();
  threads_.clear();
}

std::deque<int64_t>::iterator SerialExecutor::Runnable() {
  // A loop, not find_if with a lambda: the thread-safety analysis sees mu_ held here only.
  for (auto it = ready_.begin(); it != ready_.end(); ++it) {
    if (pending_[*it].front().weight == Weight::kLight || heavy_running_ < max_heavy_) return it;
  }
  return ready_.end();
}

void SerialExecutor::Work() {
  for (;;) {
    int64_t key = 0;
    Item item;
    {
      MutexLock l(&mu_);
      auto next = Runnable();
      // Heavy keys alone in ready_ at the limit wait for a heavy job to end (it notifies).
      while (next == ready_.end() && !(stopping_ && ready_.empty())) {
        work_.Wait(&mu_);
        next = Runnable();
      }
      if (next == ready_.end()) return;  // stopping, and nothing left
      key = *next;
      ready_.erase(next);
      busy_.insert(key);
      std::deque<Item>& q = pending_[key];
      item = std::move(q.front());
      q.pop_front();
      if (item.weight == Weight::kHeavy) ++heavy_running_;
      // Another job may start as well (the one notified for it may have taken this one).
      if (Runnable() != ready_.end()) work_.NotifyOne();
    }
    item.job();
    item.job = nullptr;  // what the job holds (a batch, a run's session) is freed here
    MutexLock l(&mu_);
    busy_.erase(key);
    if (item.weight == Weight::kHeavy) {
      --heavy_running_;
      work_.NotifyAll();  // a heavy job of another key may start now, on a waiting thread
    }
    if (!pending_[key].empty()) {
      // No wake-up: this thread checks ready_ before it waits again, so it takes a job itself
      // (this key's next one, or a key made ready and notified before).
      ready_.push_back(key);
    } else {
      pending_.erase(key);
    }
  }
}

}  // namespace cdkf::server
