// The phases of cdkf_service_bench. A phase measures one thing on the payload (tracking alone,
// SQLite alone, DDS alone, the server's work in process, the service) once per cycle; main.cpp
// runs them in the order of its table (kPhases), one after the other within a cycle, so that the
// figures of a cycle are taken under the same machine load. A new phase is one file with its
// functions plus one row of the table (and its figures in Cycle).
//
// Everything runs on the main thread; a phase may start client threads of its own.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

#include "cdkf/storage/run_store.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "cdkf/transport/dds.h"
#include "clients.h"
#include "options.h"
#include "payload.h"
#include "stats.h"

namespace cdkf::bench {

// A server the service phase measures: the process and its DDS partition.
struct Peer {
  pid_t pid = 0;
  transport::DdsConfig dds;
  client::Session* stages = nullptr;  // reads its stage histograms
};

// What the phases share: the options, the payload, the peers and what the warm-up left.
struct Bench {
  Options o;
  Payload payload;
  tracker::CdkfParams params;
  std::filesystem::path tmp;  // the temp folder (databases, logs)
  Peer echo;
  Peer server;    // --server
  Peer baseline;  // --baseline-server (pid 0: none)
  // The rows the first in-process run committed, per batch (the sqlite phase commits them).
  std::vector<std::vector<storage::FrameRow>> rows;
  // The server's memory after the warm-up and each cycle (see main.cpp).
  json memory = json::array();
  int64_t processed = 0;  // frames --server has processed so far

  // Adds `frames` to the frames processed and reads --server's VmRSS / VmHWM.
  void RecordMemory(const std::string& after, int64_t frames);
};

// What one cycle measured: every limit and every service configuration, back to back.
struct Cycle {
  int index = 0;  // 0, 1, ...
  OfflineResult tracking, track_batch, submit, end_run, commit;
  int sqlite_slow = 0;                    // commits over 5 ms
  std::vector<double> get_run_ms;         // RunStore::GetRun after each commit
  std::vector<PhaseResult> dds, service;  // 1c-w1, 1c-wW, Nc-w1, Nc-wW
  std::vector<PhaseResult> baseline;      // the same with --baseline-server (empty without)
  std::string loadavg;
};

struct Phase {
  const char* name;
  const char* measures;       // one line: what it measures
  void (*warm_up)(Bench& b);  // once before the cycles; may be null
  void (*measure)(Bench& b, Cycle* cycle);
};

// scaling_phase.cpp (--scaling N, with --server-store): 1 server on SQLite against 1..N servers
// sharing the PostgreSQL database, the database's commit rate with 1..N writers alone, the CPU
// per frame of each part and the projection per added machine; prints its tables (and --json)
// and returns the exit code. `machine` is what the report says of this machine.
int RunScaling(Bench& b, int max_servers, const json& machine);

// tracking_phase.cpp: tracker::TrackSequence alone on the same frames and preset, no I/O, one
// thread; and batch by batch (CdkfPipeline::Step on each batch's frames) for a latency floor.
void WarmUpTracking(Bench& b);
void MeasureTracking(Bench& b, Cycle* cycle);

// in_process_phase.cpp: TrackingService::SubmitBatch / EndRun on a temp database, wired as the
// server wires it: the server's own work (validation, tracking, per-frame metrics, encoding,
// commit; the evaluation). The warm-up run leaves the committed rows in Bench::rows.
void WarmUpInProcess(Bench& b);
void MeasureInProcess(Bench& b, Cycle* cycle);

// sqlite_phase.cpp: RunStore::CommitBatch of the same rows and input blobs: the database.
void MeasureSqlite(Bench& b, Cycle* cycle);
// The rows of `run` in `db_path`, per batch of the payload (the exact rows a commit contains).
std::vector<std::vector<storage::FrameRow>> ReadBackRows(const std::string& db_path, int64_t run,
                                                         const Payload& payload);
// EncodeInput of every batch of a pass, `passes` times: [ms] per batch.
Stats EncodeCost(const Payload& payload, int passes);

// dds_phase.cpp: the same FrameBatches through the client's Session to the echo peer.
void WarmUpDds(Bench& b);
void MeasureDds(Bench& b, Cycle* cycle);

// service_phase.cpp: the real cdkf-server with 1 and N clients; with --baseline-server the
// baseline server too, each configuration on both servers one after the other.
void WarmUpService(Bench& b);
void MeasureService(Bench& b, Cycle* cycle);

}  // namespace cdkf::bench
