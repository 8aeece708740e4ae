// ServerConfig: every option of cdkf-server in one struct, and one table that binds each option
// to its command-line flag and to its key in a --config file, so that the two cannot drift
// apart.
//
// A --config file is a JSON object of any of the keys; an option given on the command line wins
// over the file. Every key is checked for its type and range; an unknown key, a wrong type or a
// value out of range is an InvalidArgument naming the file and the key.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <variant>
#include <vector>

#include "cdkf/server/tracking_service.h"
#include "cdkf/status.h"

namespace cdkf::server {

struct ServerConfig {
  std::string db = "cdkf.sqlite";  // SQLite database file (created if missing)
  std::string store;               // a PostgreSQL URI instead of db ("" = SQLite)
  std::string dds_config;          // Cyclone DDS XML; "" = $CYCLONEDDS_URI, else loopback
  int64_t domain = 0;              // DDS domain id
  std::string partition = "cdkf";  // DDS partition
  int64_t workers = 2;             // runs processed in parallel
  int64_t abandon_after_s = 600;   // [s] without a batch before a run is failed as abandoned
  int64_t max_agents = ServiceLimits{}.max_agents_per_frame;
  int64_t max_boxes = ServiceLimits{}.max_boxes_per_frame;
  int64_t max_batch_frames = ServiceLimits{}.max_frames_per_batch;
  int64_t max_runs = ServiceLimits{}.max_runs_in_flight;
  int64_t max_runs_per_client = ServiceLimits{}.max_runs_per_client;
  int64_t max_gt_boxes = ServiceLimits{}.max_gt_boxes_per_frame;
  int64_t max_run_frames = ServiceLimits{}.max_frames_per_run;
  int64_t max_run_boxes = ServiceLimits{}.max_boxes_per_run;
  int64_t max_eval_seconds = 600;  // [s] ServiceLimits::max_evaluation_time
  int64_t checkpoint_ms = 100;     // [ms] between the background WAL checkpoints
  int64_t max_db_mb = 0;           // [MiB] largest database; 0 = no limit
  // Clients are in partitions "<partition>/<identity>" (cdkf --identity); a run belongs to the
  // identity that began it (transport/security/README.md, "Identities").
  bool client_partitions = false;
  bool private_runs = false;   // clients see only their own runs (needs client_partitions)
  int64_t discovery_ms = 500;  // [ms] looking for other servers before starting; 0 = do not
  bool shared = false;         // several servers on the --store database (run leases)
  int64_t lease_s = 10;        // [s] a run's lease when shared
  // [s] a run without its first batch this long after its begin is abandoned
  int64_t first_batch_within_s = ServiceLimits{}.first_batch_within.count();
  // [s] at the limit of runs, a run idle this long may be given up to a client holding fewer
  int64_t evict_idle_after_s = ServiceLimits{}.evictable_idle.count();
  int64_t begins_per_minute = ServiceLimits{}.begins_per_minute;  // BeginRuns per client; 0 = any
  int64_t begin_burst = ServiceLimits{}.begin_burst;              // of those, at once
  int64_t heavy_batch_cost = 1000000;  // [pairs] DdsFrontend::Options::heavy_batch_cost
  int64_t heavy_eval_cost = 20000000;  // [box pairs] DdsFrontend::Options::heavy_eval_cost

  ServiceLimits Limits() const;
};

// One option: its command-line flag, its key in a --config file, its help text, the field it
// sets, and for integers the inclusive range. A bool is a flag on the command line and true or
// false in a --config file.
struct ServerOption {
  const char* flag;  // "--max-agents"
  const char* key;   // "max_agents"
  const char* help;
  std::variant<std::string*, int64_t*, bool*> field;
  int64_t min = 0, max = 0;
};

// The table, bound to the fields of *config, in the order `cdkf-server --help` lists them.
std::vector<ServerOption> ServerOptions(ServerConfig* config);
// The options' --config keys, comma-separated ("db, dds_config, ...").
std::string ServerOptionKeys(const std::vector<ServerOption>& options);

// Applies the keys of a configuration document (`source` names it in errors), except those of
// the options whose flags are in `given` (the command line's).
Status ApplyServerConfig(const std::string& json_text, const std::string& source,
                         const std::set<std::string>& given, ServerConfig* config);
Status ApplyServerConfigFile(const std::string& path, const std::set<std::string>& given,
                             ServerConfig* config);
// InvalidArgument when options contradict each other (--private-runs without
// --client-partitions).
Status CheckServerConfig(const ServerConfig& config);

}  // namespace cdkf::server
