// Clients of cdkf_service_bench: runs streamed through cdkf's client::Session (client/rpc.h), as
// `cdkf submit` streams them, by one or more client threads against a peer (cdkf-server or the
// echo), and what one such configuration measured (a PhaseResult). The only file of the
// benchmark that uses client::Session.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/protocol/latency_histogram.h"
#include "cdkf/transport/dds.h"
#include "payload.h"
#include "stats.h"

namespace cdkf::client {
class Session;
}

namespace cdkf::bench {

// cdkf-server's stage histograms (its status reply's "stages", latency_histogram.h) by stage.
using StageSnapshots = std::map<std::string, protocol::LatencyHistogram::Snapshot>;

// A session that reads a server's stage histograms (connected: one request answered). Exits
// with a message when none can be created. (Shared: its owners need not see client::Session.)
std::shared_ptr<client::Session> ConnectStatusSession(const transport::DdsConfig& dds);

// One configuration: `clients` sessions streaming `runs` runs each. frames_per_s counts the time
// in which at least one client is streaming (first batch sent to last ack of each run; BeginRun
// and EndRun of a client alone are not counted); wall_fps counts everything from the first
// BeginRun to the last ack.
struct PhaseResult {
  std::string name;
  StageSnapshots stages;  // what the server's stage histograms counted during the phase
  int clients = 0, window = 0, runs_per_client = 0;
  int64_t frames = 0, batches = 0;
  double wall_s = 0, stream_s = 0;
  double fps = 0, wall_fps = 0, batches_per_s = 0;
  double peer_cpu_s = 0, client_cpu_s = 0;  // CPU of the server (or echo) and of the clients
  Stats latency, begin, end;
  std::vector<double> latency_ms, begin_ms, end_ms;  // the samples behind the Stats
};

json ToJson(const PhaseResult& p);

// `clients` threads, one Session each, submit `runs` runs of the payload with `window` batches
// in flight, all starting together; `peer` is the process whose CPU time is counted, and
// `stages_session` (may be null) reads the server's stage histograms before and after. Exits
// with a message when a client fails.
PhaseResult RunClients(const std::string& name, const transport::DdsConfig& dds,
                       const Payload& payload, int clients, int window, int runs,
                       const std::string& preset, pid_t peer,
                       client::Session* stages_session = nullptr);

// The rounds of one configuration (one per cycle) as one phase.
PhaseResult Merge(const std::vector<PhaseResult>& rounds);

// One line of the "Over DDS on loopback" table.
void PrintPhase(const char* label, const PhaseResult& p);

}  // namespace cdkf::bench
