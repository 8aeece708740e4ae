#include "cdkf/server/serial_executor.h"

#include <pthread.h>

#include <algorithm>

namespace cdkf::server {

SerialExecutor::SerialExecutor(int threads, const std::string& name) {
  for (int i = 0; i < std::max(1, threads); ++i) {
    threads_.emplace_back([this, thread_name = name + "-" + std::to_string(i + 1)] {
      (void)pthread_setname_np(pthread_self(), thread_name.substr(0, 15).c_str());
      Work();
    });
  }
}

SerialExecutor::~SerialExecutor() { Shutdown(); }

bool SerialExecutor::Submit(int64_t key, Job job) {
  MutexLock l(&mu_);
  if (stopping_) return false;
  std::deque<Job>& q = pending_[key];
  const bool idle = q.empty() && !busy_.count(key);
  q.push_back(std::move(job));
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

void SerialExecutor::Work() {
  for (;;) {
    int64_t key = 0;
    Job job;
    {
      MutexLock l(&mu_);
      while (!stopping_ && ready_.empty()) work_.Wait(&mu_);
      if (ready_.empty()) return;  // stopping, and nothing left
      key = ready_.front();
      ready_.pop_front();
      busy_.insert(key);
      std::deque<Job>& q = pending_[key];
      job = std::move(q.front());
      q.pop_front();
    }
    job();
    MutexLock l(&mu_);
    busy_.erase(key);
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
