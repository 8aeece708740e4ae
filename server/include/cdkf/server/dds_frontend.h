// DdsFrontend: cdkf-server's transport side. It takes Requests and FrameBatches from Cyclone DDS
// (transport/), hands them to the TrackingService, and writes one Reply per Request and one
// acknowledgement Reply per FrameBatch (after the batch is committed to the store).
//
// The messages are typed (protocol/messages.h: the request kinds, their bodies and replies); a
// FrameBatch becomes ValidFrames at this edge (wire_adapter.h). Threads (server/README.md):
//   request thread   answers the short requests (RequestHandlers) and queues the long ones
//   queries          a SerialExecutor keyed by client (2 threads): listings and tracks, which
//                    read much of the store, so that status and BeginRun are answered meanwhile
//   batch thread     takes FrameBatches and queues them
//   workers          a SerialExecutor keyed by run: a run's batches, its EndRun and its resume
//                    replay in arrival order, runs in parallel (`workers` threads)
//   evaluations      a second SerialExecutor keyed by run (`workers` threads): a run's
//                    evaluation (~360 ms for a long run), off the workers
//   committer        commits tracked batches and completes evaluated runs, in the order handed
//                    over, and answers each
// so a run's next batch is tracked while the previous one commits, and a slow run does not hold
// up the others. Heavy work (a batch or an evaluation whose estimated cost passes
// Options::heavy_batch_cost / heavy_eval_cost) takes at most all but one of the workers' and
// the evaluations' threads (at least two threads each), so a small run's batches and EndRun
// never queue behind a large run's.
//
// Thread-safe: Run() blocks until Stop() (from any thread, e.g. a signal handler's thread).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "cdkf/protocol/messages.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/server/wire_adapter.h"
#include "cdkf/transport/dds.h"

namespace cdkf::server {

using protocol::ReplyCode;

class DdsFrontend {
 public:
  struct Options {
    transport::DdsConfig dds;
    int workers = 2;  // runs processed in parallel
    std::string version = "dev";
    std::chrono::seconds abandon_after{600};  // a run without batches this long is failed
    // A batch whose frames cost more than this (the sum over its frames of detections squared
    // plus detections times ground-truth boxes [pairs]) is heavy work on the workers.
    int64_t heavy_batch_cost = 1000000;
    // A run whose evaluation costs more than this (RunSession::EvaluationCost [box pairs]) is
    // evaluated as heavy work.
    int64_t heavy_eval_cost = 20000000;
    // Clients in partitions "<dds.partition>/<identity>", answered there; the identity owns its
    // runs (ServerConfig::client_partitions).
    bool client_partitions = false;
    bool private_runs = false;  // a client sees only its own runs (needs client_partitions)
    // Several servers on the database (ServerConfig::shared): a request that no run in this
    // server's memory decides is answered by one of the live servers of the store, chosen by
    // the sender (their announcements in discovery, each once it answered a probe of this
    // server: protocol/server_probe.h); batches, EndRun and Abort of a run held
    // elsewhere are left to its holder.
    bool shared = false;
    // Called (from the request thread) with a warning worth a log line: a server with another
    // database that appeared on this partition after the start and answered a probe
    // (dds.user_data announces this one). Null: no such check.
    std::function<void(const std::string&)> warn;
    // Fault injection (tests/client/hostile_load_test.cpp): the first this many replies to each
    // participant are dropped, as DDS drops a reply written before the server's writer matched
    // the client's reply reader (seconds after the client saw the writer, on a loaded server).
    int drop_first_replies_for_testing = 0;
  };

  static Result<std::unique_ptr<DdsFrontend>> Create(const Options& options,
                                                     TrackingService* service);
  ~DdsFrontend();

  // Serves until Stop(); finishes the batches in hand first.
  Status Run();
  void Stop();

 private:
  struct Impl;
  explicit DdsFrontend(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace cdkf::server
