// FailureLedger: runs that failed (a commit the store refused) and whose failed status the store
// has not taken yet: a full disk refuses that write like the commit. Until it is stored, queries
// report the run as failed from here, a resume stores it first, and the DDS front end retries
// every entry once a second (TrackingService::RecordPendingFailures).
//
// Thread-safe. Lock order: after a RunSession's locks, before the SharedStore's.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/mutex.h"
#include "cdkf/status.h"
#include "shared_store.h"

namespace cdkf::server {

class FailureLedger {
 public:
  // Notes that `run` failed with `evaluation_json` ({"error": ...}) to be stored.
  void Add(int64_t run, std::string evaluation_json) EXCLUDES(mu_);
  // Stores the failure of `run` if it is pending; OK when stored or nothing is pending (or the
  // run is no longer running in the store, aborted since, say), the store's error otherwise.
  Status Record(int64_t run, SharedStore& store) EXCLUDES(mu_);
  // The pending evaluation of `run`, if any.
  std::optional<std::string> Find(int64_t run) const EXCLUDES(mu_);
  bool empty() const EXCLUDES(mu_);
  std::vector<int64_t> Runs() const EXCLUDES(mu_);

 private:
  mutable Mutex mu_;
  std::map<int64_t, std::string> pending_ GUARDED_BY(mu_);  // run -> its evaluation JSON
};

}  // namespace cdkf::server
