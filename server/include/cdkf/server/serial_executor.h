// SerialExecutor: a pool of threads that runs jobs keyed by a run: the jobs of one key one at a
// time, in the order they were submitted, the jobs of different keys in parallel. The DDS front
// end runs every long job of a run on it (tracking a batch, handing an EndRun to the evaluator,
// replaying a run to resume it), so no long job runs on a DDS reader's thread and a slow run
// holds up only itself.
//
// Thread-safe. Submit may be called from any thread (also from a job); Shutdown runs every job
// submitted before it, then joins the threads.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/mutex.h"

namespace cdkf::server {

class SerialExecutor {
 public:
  using Job = std::function<void()>;

  // Starts `threads` (at least 1) threads named "<name>-1", "<name>-2", ... (15 characters at
  // most, as top -H and gdb show them).
  SerialExecutor(int threads, const std::string& name);
  ~SerialExecutor();  // Shutdown()
  SerialExecutor(const SerialExecutor&) = delete;
  SerialExecutor& operator=(const SerialExecutor&) = delete;

  // Queues `job` behind the jobs of `key`. Returns false (and drops the job) after Shutdown.
  bool Submit(int64_t key, Job job) EXCLUDES(mu_);
  // Runs what is queued, then stops the threads. Idempotent.
  void Shutdown() EXCLUDES(mu_);

 private:
  void Work() EXCLUDES(mu_);

  Mutex mu_;
  CondVar work_;                                                // a key became ready, or shutdown
  std::map<int64_t, std::deque<Job>> pending_ GUARDED_BY(mu_);  // jobs not started, per key
  std::deque<int64_t> ready_ GUARDED_BY(mu_);  // keys with jobs and no job running, FIFO
  std::set<int64_t> busy_ GUARDED_BY(mu_);     // keys with a job running
  bool stopping_ GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;  // set in the constructor, joined by Shutdown
};

}  // namespace cdkf::server
