// RunRegistry: the runs in progress on this server (begun or resumed, not ended) and the limit on
// how many there may be. A run leaves it when it completes, is aborted or abandoned, or is
// rebuilt by a resume.
//
// Thread-safe. Lock order: the registry's lock is taken alone, except that Idle try-locks each
// session's tracking lock under it (a try-lock cannot deadlock).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/mutex.h"
#include "cdkf/status.h"
#include "run_session.h"

namespace cdkf::server {

class RunRegistry {
 public:
  RunRegistry(int max_runs, int max_runs_per_client)
      : max_runs_(max_runs), max_runs_per_client_(max_runs_per_client) {}

  // InvalidArgument "<what>: N runs are in progress, the limit is M" when full, or when `client`
  // ("" = in process: no per-client limit) has its limit of runs in progress.
  Status CheckRoom(const std::string& what, const std::string& client) const EXCLUDES(mu_);
  // Adds (or replaces) a run, counted against `client`.
  void Put(std::shared_ptr<RunSession> run, const std::string& client) EXCLUDES(mu_);
  // NotFound "run N is not in progress on this server".
  Result<std::shared_ptr<RunSession>> Find(int64_t run) const EXCLUDES(mu_);
  std::shared_ptr<RunSession> Lookup(int64_t run) const EXCLUDES(mu_);  // null when absent
  // Removes `run` if it is still the session `which` (a resume may have replaced it).
  void Remove(int64_t run, const RunSession* which) EXCLUDES(mu_);
  std::vector<int64_t> Ids() const EXCLUDES(mu_);
  // The runs idle for longer than `max_idle`, with their idle time [s].
  std::vector<std::pair<std::shared_ptr<RunSession>, double>> Idle(
      std::chrono::steady_clock::duration max_idle) const EXCLUDES(mu_);

 private:
  struct Entry {
    std::shared_ptr<RunSession> run;
    std::string client;  // who began or resumed it
  };
  const int max_runs_;
  const int max_runs_per_client_;
  mutable Mutex mu_;
  std::map<int64_t, Entry> runs_ GUARDED_BY(mu_);
};

}  // namespace cdkf::server
