// RunRegistry: the runs in progress on this server (begun or resumed, not ended), the limits on
// how many there may be, and which run gives up its slot when the server is full. A run leaves it
// when it completes, is aborted or abandoned, or is rebuilt by a resume.
//
// Fairness at the limit (ChooseEviction): when every slot is taken, a client holding fewer runs
// than another still gets one. The run given up is the longest-idle evictable run (one that never
// took a batch, or one idle for at least `evictable_idle`) of the client holding the most runs,
// and only when that client holds at least two runs more than the one asking; a run busy
// tracking or evaluating is never given up. So eight clients that fill the server with batchless
// runs cannot keep a ninth out, and a client with one active run never loses it.
//
// The registry remembers why the server ended the runs it ended itself (abandoned, evicted), so
// that their owner's next request is told why rather than only that the run is gone.
//
// Thread-safe. Lock order: the registry's lock is taken alone, except that it try-locks each
// session's tracking lock under it (a try-lock cannot deadlock).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/mutex.h"
#include "cdkf/status.h"
#include "run_session.h"

namespace cdkf::server {

// One run in progress as the fairness rule sees it.
struct HeldRun {
  int64_t run = 0;
  std::string client;  // its owner key ("" = in process)
  bool busy = false;   // tracking or evaluating now
  double idle_s = 0;   // [s] since its last activity
  bool took_batch = false;
};

// The run of `runs` to give up so that `client` (holding fewer runs than another) gets a slot:
// see the file comment. nullopt when no run may be given up (then the begin is refused).
// `evictable_idle_s` [s]: a run that took batches is evictable once idle this long.
std::optional<size_t> ChooseEviction(const std::vector<HeldRun>& runs, const std::string& client,
                                     double evictable_idle_s);

class RunRegistry {
 public:
  struct Limits {
    int max_runs = 64;            // runs in progress
    int max_runs_per_client = 8;  // of those, per client
    std::chrono::steady_clock::duration evictable_idle = std::chrono::seconds(10);
  };
  explicit RunRegistry(Limits limits) : limits_(limits) {}

  // Whether `client` ("" = in process: no per-client limit, never evicts) may add a run. OK with
  // nothing to do; OK with a run to end first (at the limit, the fairness rule chose it: the
  // caller ends it as abandoned with `*reason`, then adds its own); InvalidArgument
  // "<what>: N runs are in progress, the limit is M" when full and nothing may be given up, or
  // when `client` has its limit of runs in progress.
  Status CheckRoom(const std::string& what, const std::string& client,
                   std::shared_ptr<RunSession>* evict, std::string* reason) const EXCLUDES(mu_);
  // Adds (or replaces) a run, counted against `client`.
  void Put(std::shared_ptr<RunSession> run, const std::string& client) EXCLUDES(mu_);
  // NotFound "run N is not in progress on this server", with why when the server ended it.
  Result<std::shared_ptr<RunSession>> Find(int64_t run) const EXCLUDES(mu_);
  std::shared_ptr<RunSession> Lookup(int64_t run) const EXCLUDES(mu_);  // null when absent
  // Removes `run` if it is still the session `which` (a resume may have replaced it).
  void Remove(int64_t run, const RunSession* which) EXCLUDES(mu_);
  // Remembers why the server itself ended `run` (the last kEndedMemory such runs).
  void RecordEnded(int64_t run, const std::string& why) EXCLUDES(mu_);
  std::vector<int64_t> Ids() const EXCLUDES(mu_);
  // The runs idle for longer than `max_idle`, or that never took a batch and are idle for longer
  // than `batchless`, with their idle time [s] and whether they took a batch.
  struct Idle {
    std::shared_ptr<RunSession> run;
    double idle_s = 0;
    bool took_batch = false;
  };
  std::vector<Idle> IdleRuns(std::chrono::steady_clock::duration max_idle,
                             std::chrono::steady_clock::duration batchless) const EXCLUDES(mu_);

 private:
  struct Entry {
    std::shared_ptr<RunSession> run;
    std::string client;  // who began or resumed it
  };
  static constexpr size_t kEndedMemory = 4096;
  const Limits limits_;
  mutable Mutex mu_;
  std::map<int64_t, Entry> runs_ GUARDED_BY(mu_);
  std::map<int64_t, std::string> ended_ GUARDED_BY(mu_);  // run -> why the server ended it
  std::deque<int64_t> ended_order_ GUARDED_BY(mu_);
};

}  // namespace cdkf::server
