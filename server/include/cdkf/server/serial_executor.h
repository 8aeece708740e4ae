// SerialExecutor: a pool of threads that runs jobs keyed by a run: the jobs of one key one at a
// time, in the order they were submitted, the jobs of different keys in parallel. The DDS front
// end runs every long job of a run on it (tracking a batch, handing an EndRun to the evaluator,
// replaying a run to resume it), so no long job runs on a DDS reader's thread and a slow run
// holds up only itself.
//
// Heavy jobs (Weight::kHeavy: a batch of a thousand detections a frame, the evaluation of a run
// of a million box pairs) may occupy at most `max_heavy` threads at once, so that light jobs
// always find a thread: a light job waits for at most the jobs on the threads heavy work leaves
// free, never behind heavy ones. A key's jobs still run in submission order, so a heavy job at
// the front of its key holds up only that key's later jobs.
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
  enum class Weight { kLight, kHeavy };

  // Starts `threads` (at least 1) threads named "<name>-1", "<name>-2", ... (15 characters at
  // most, as top -H and gdb show them), of which at most `max_heavy` run heavy jobs at once
  // (0, or not below `threads`: no limit).
  SerialExecutor(int threads, const std::string& name, int max_heavy = 0);
  ~SerialExecutor();  // Shutdown()
  SerialExecutor(const SerialExecutor&) = delete;
  SerialExecutor& operator=(const SerialExecutor&) = delete;

  // Queues `job` behind the jobs of `key`. Returns false (and drops the job) after Shutdown.
  bool Submit(int64_t key, Job job, Weight weight = Weight::kLight) EXCLUDES(mu_);
  // Runs what is queued, then stops the threads. Idempotent.
  void Shutdown() EXCLUDES(mu_);

 private:
  struct Item {
    Job job;
    Weight weight = Weight::kLight;
  };
  void Work() EXCLUDES(mu_);
  // The first ready key whose next job may start now (a heavy one only under the limit), taken
  // out of ready_; ready_.end() when there is none.
  std::deque<int64_t>::iterator Runnable() REQUIRES(mu_);

  const int max_heavy_;  // heavy jobs running at once, at most
  Mutex mu_;
  CondVar work_;  // a key became ready, a heavy job ended, or shutdown
  std::map<int64_t, std::deque<Item>> pending_ GUARDED_BY(mu_);  // jobs not started, per key
  std::deque<int64_t> ready_ GUARDED_BY(mu_);  // keys with jobs and no job running, FIFO
  std::set<int64_t> busy_ GUARDED_BY(mu_);     // keys with a job running
  int heavy_running_ GUARDED_BY(mu_) = 0;
  bool stopping_ GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;  // set in the constructor, joined by Shutdown
};

}  // namespace cdkf::server
