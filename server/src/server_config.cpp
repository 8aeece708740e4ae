#include "cdkf/server/server_config.h"

#include <nlohmann/json.hpp>
#include <sstream>

#include "cdkf/dataset/bounded_json.h"

namespace cdkf::server {

ServiceLimits ServerConfig::Limits() const {
  ServiceLimits l;
  l.max_agents_per_frame = static_cast<int>(max_agents);
  l.max_boxes_per_frame = static_cast<int>(max_boxes);
  l.max_frames_per_batch = static_cast<int>(max_batch_frames);
  l.max_runs_in_flight = static_cast<int>(max_runs);
  l.max_runs_per_client = static_cast<int>(max_runs_per_client);
  l.max_gt_boxes_per_frame = static_cast<int>(max_gt_boxes);
  l.max_frames_per_run = static_cast<int>(max_run_frames);
  l.max_boxes_per_run = max_run_boxes;
  l.max_evaluation_time = std::chrono::seconds(max_eval_seconds);
  l.first_batch_within = std::chrono::seconds(first_batch_within_s);
  l.evictable_idle = std::chrono::seconds(evict_idle_after_s);
  l.begins_per_minute = static_cast<int>(begins_per_minute);
  l.begin_burst = static_cast<int>(begin_burst);
  return l;
}

std::vector<ServerOption> ServerOptions(ServerConfig* c) {
  return {
      {"--db", "db", "SQLite database file (created if missing)", &c->db},
      {"--store", "store",
       "PostgreSQL database instead of the SQLite --db: a libpq URI, postgresql://HOST:PORT/DB "
       "(one server per database for now)",
       &c->store},
      {"--dds-config", "dds_config",
       "Cyclone DDS XML configuration (default: $CYCLONEDDS_URI, else the loopback file)",
       &c->dds_config},
      {"--domain", "domain", "DDS domain id", &c->domain, 0, 230},
      {"--partition", "partition", "DDS partition", &c->partition},
      {"--workers", "workers", "Runs processed in parallel", &c->workers, 1, 64},
      {"--abandon-after", "abandon_after",
       "Seconds without a batch after which a run is failed as abandoned", &c->abandon_after_s, 1,
       86400 * 7},
      {"--max-agents", "max_agents", "Agents per frame", &c->max_agents, 1, 1000},
      {"--max-boxes", "max_boxes", "Detections per frame", &c->max_boxes, 1, 1000000},
      {"--max-batch-frames", "max_batch_frames", "Frames per batch", &c->max_batch_frames, 1,
       1000000},
      {"--max-runs", "max_runs", "Runs in progress", &c->max_runs, 1, 100000},
      {"--max-runs-per-client", "max_runs_per_client", "Runs in progress per client",
       &c->max_runs_per_client, 1, 100000},
      {"--first-batch-within", "first_batch_within",
       "Seconds a begun run may go without its first batch before it is failed as abandoned "
       "(a slot held by a run that never streams)",
       &c->first_batch_within_s, 1, 86400 * 7},
      {"--evict-idle-after", "evict_idle_after",
       "At --max-runs, a client holding fewer runs than another still begins one: the longest-idle "
       "run of the client holding the most is failed as abandoned (evicted), if it took no batch "
       "or has been idle this many seconds",
       &c->evict_idle_after_s, 1, 86400 * 7},
      {"--begins-per-minute", "begins_per_minute",
       "BeginRuns per client a minute (a token bucket; 0: no limit); a faster client is told when "
       "to retry",
       &c->begins_per_minute, 0, 1000000},
      {"--begin-burst", "begin_burst", "BeginRuns per client at once (the token bucket's size)",
       &c->begin_burst, 1, 100000},
      {"--heavy-batch-cost", "heavy_batch_cost",
       "A batch costing more (per frame: detections squared plus detections times ground-truth "
       "boxes, summed) is heavy work: it takes at most all but one of the worker threads",
       &c->heavy_batch_cost, 1, int64_t{1} << 60},
      {"--heavy-eval-cost", "heavy_eval_cost",
       "A run whose evaluation costs more (its boxes plus, per frame, ground-truth boxes times "
       "tracks) is evaluated as heavy work: at most all but one of the evaluation threads, so a "
       "small run's end is evaluated at once",
       &c->heavy_eval_cost, 1, int64_t{1} << 60},
      {"--max-gt-boxes", "max_gt_boxes", "Ground-truth boxes per frame", &c->max_gt_boxes, 0,
       1000000},
      {"--max-run-frames", "max_run_frames", "Frames per run (what its evaluation holds in memory)",
       &c->max_run_frames, 1, 100000000},
      {"--max-run-boxes", "max_run_boxes",
       "Ground-truth boxes and detections per run (what its evaluation holds in memory)",
       &c->max_run_boxes, 1, int64_t{1} << 40},
      {"--max-eval-seconds", "max_eval_seconds",
       "Longest a run's evaluation may take; past it the EndRun is refused and the run stays open",
       &c->max_eval_seconds, 1, 86400},
      {"--checkpoint-ms", "checkpoint_ms", "Milliseconds between the background WAL checkpoints",
       &c->checkpoint_ms, 1, 60000},
      {"--max-db-mb", "max_db_mb",
       "Largest size of the database on disk in MiB, its file and write-ahead log together (0: no "
       "limit); a commit past it fails its run like a full disk",
       &c->max_db_mb, 0, int64_t{1} << 30},
      {"--client-partitions", "client_partitions",
       "Serve clients in partitions PARTITION/<identity> (cdkf --identity), one each, which DDS "
       "Security grants tie to each identity (scripts/gen-dds-security.sh): a run then belongs to "
       "the identity that began it, and a client reads only its own replies. Private only under "
       "DDS Security: without it any participant may read or write any partition",
       &c->client_partitions},
      {"--discovery-ms", "discovery_ms",
       "Milliseconds to look for other cdkf-servers on the domain before starting: one on this "
       "partition with another database makes this one refuse to start (0: do not look)",
       &c->discovery_ms, 0, 60000},
      {"--shared", "shared",
       "Share the --store database with other cdkf-servers on this partition: each run is held "
       "by one server under a lease it renews, a new run or query is answered by one of them, "
       "and the runs of a server that dies are continued on another",
       &c->shared},
      {"--lease-seconds", "lease_seconds",
       "With --shared: seconds a run stays held by its server without a renewal", &c->lease_s, 2,
       3600},
      {"--private-runs", "private_runs",
       "Clients see only their own runs in runs, summary and tracks (needs --client-partitions; "
       "private only under DDS Security, without which any participant may claim any identity)",
       &c->private_runs},
  };
}

std::string ServerOptionKeys(const std::vector<ServerOption>& options) {
  std::string keys;
  for (const ServerOption& o : options) keys += (keys.empty() ? "" : ", ") + std::string(o.key);
  return keys;
}

Status ApplyServerConfig(const std::string& json_text, const std::string& source,
                         const std::set<std::string>& given, ServerConfig* config) {
  CDKF_ASSIGN_OR_RETURN(const nlohmann::json doc, dataset::ParseJson(json_text, source));
  if (!doc.is_object()) return Status::InvalidArgument(source + ": must be a JSON object");
  const std::vector<ServerOption> options = ServerOptions(config);
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    const ServerOption* option = nullptr;
    for (const ServerOption& o : options)
      if (it.key() == o.key) option = &o;
    if (!option) {
      return Status::InvalidArgument(source + ": unknown key '" + it.key() + "' (" +
                                     ServerOptionKeys(options) + ")");
    }
    if (given.count(option->flag)) continue;  // the command line wins
    const std::string at = source + ": " + option->key;
    if (auto* s = std::get_if<std::string*>(&option->field)) {
      if (!it->is_string()) return Status::InvalidArgument(at + ": must be a string");
      **s = it->get<std::string>();
      continue;
    }
    if (auto* b = std::get_if<bool*>(&option->field)) {
      if (!it->is_boolean()) return Status::InvalidArgument(at + ": must be true or false");
      **b = it->get<bool>();
      continue;
    }
    if (!it->is_number_integer()) return Status::InvalidArgument(at + ": must be an integer");
    const int64_t v = it->get<int64_t>();
    if (v < option->min || v > option->max) {
      return Status::InvalidArgument(at + ": must be in [" + std::to_string(option->min) + ", " +
                                     std::to_string(option->max) + "], got " + it->dump());
    }
    *std::get<int64_t*>(option->field) = v;
  }
  return Status::Ok();
}

Status CheckServerConfig(const ServerConfig& config) {
  if (config.shared && config.store.empty()) {
    return Status::InvalidArgument(
        "--shared needs --store postgresql://...: a SQLite file has "
        "one server");
  }
  if (config.private_runs && !config.client_partitions) {
    return Status::InvalidArgument(
        "--private-runs needs --client-partitions: without identities a client's next process "
        "could not see its own runs");
  }
  return Status::Ok();
}

Status ApplyServerConfigFile(const std::string& path, const std::set<std::string>& given,
                             ServerConfig* config) {
  CDKF_ASSIGN_OR_RETURN(const std::string text,
                        dataset::ReadBoundedFile(path, dataset::kMaxJsonBytes, "--config"));
  return ApplyServerConfig(text, path, given, config);
}

}  // namespace cdkf::server
