// How long batches and EndRuns spend in each stage, since the server started (the status reply's
// "stages"; benchmarks/SERVICE.md). In the order a batch passes them:
//   queue         taken from DDS -> a worker starts it (behind its run's earlier batches, or
//                 waiting for a free worker)
//   track         validation and tracking (TrackingService::TrackBatch) on the worker
//   commit_queue  handed over -> the committer takes it (behind other runs' commits)
//   commit        the store's commit (TrackingService::CommitTracked) and the ack written
//   batch         taken from DDS -> ack written: the server's part of a batch's latency
//   evaluate      a run's evaluation (TrackingService::EvaluateEnd) on the evaluation executor
//   end_run       EndRun taken from DDS -> its reply written (its run's batches first)
// Thread-safe (LatencyHistogram::Add is lock-free).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "cdkf/protocol/latency_histogram.h"

namespace cdkf::server {

struct ServiceStages {
  protocol::LatencyHistogram queue, track, commit_queue, commit, batch, evaluate, end_run;

  std::vector<std::pair<std::string, protocol::LatencyHistogram::Snapshot>> Read() const {
    return {
        {"queue", queue.Read()},    {"track", track.Read()}, {"commit_queue", commit_queue.Read()},
        {"commit", commit.Read()},  {"batch", batch.Read()}, {"evaluate", evaluate.Read()},
        {"end_run", end_run.Read()}};
  }
};

}  // namespace cdkf::server
