// DdsFrontend: cdkf-server's transport side. It takes Requests and FrameBatches from Cyclone DDS
// (transport/), hands them to the TrackingService, and writes one Reply per Request and one
// acknowledgement Reply per FrameBatch (after the batch is committed to SQLite).
//
// Protocol (schema/README.md, "Wire schema"): replies echo (client_id, request_id); code 0 is
// success, kBadRequest / kNotFound / kInternal an error with a message. Request bodies and reply
// bodies are JSON:
//   kBeginRun  {"name", "preset" | "config", "dataset", "protocol", "iou"} -> run_id
//   kEndRun    run_id                                                    -> evaluation
//   kAbort     run_id, {"reason"}
//   kQueryRuns {"name", "preset"}                                        -> [run, ...]
//   kSummary   run_id                                                    -> {"run", "evaluation"}
//   kStatus    -> {"version", "active_runs", "workers", "stages"}: "stages" holds the
//              latency histograms (latency_histogram.h) of each stage of a batch and an EndRun
//              since the server started (queue, track, commit_queue, commit, batch, evaluate,
//              end_run; dds_frontend.cpp says what each spans)
//   kTracks    run_id, {"sequence", "frame" (optional)}                  -> [track, ...]
//   kResume    run_id -> last_frame_committed, {"next_batch", "frames", "sequence", "frame",
//              "replayed"} (TrackingService::ResumeRun; the replay runs on the request thread)
//   FrameBatch (run_id, batch, frames)  -> ack: last_frame_committed, {"batch", "duplicate"}
// Batches are processed by `workers` threads, at most one per run at a time, in batch order per
// run; a slow run does not hold up the others.
//
// Thread-safe: Run() blocks until Stop() (from any thread, e.g. a signal handler's thread).
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include "cdkf/server/tracking_service.h"
#include "cdkf/transport/dds.h"

namespace cdkf::server {

enum ReplyCode : int32_t { kOk = 0, kBadRequest = 1, kNotFound = 2, kInternal = 3 };

// One run of the wire as the TrackingService sees it.
std::vector<FrameInput> ToFrameInputs(const transport::FrameBatch& batch);
// The planar ego_T_agent of a row-major 4x4 in sensor axes (identity -> identity).
tracker::PlanarTransform ToPlanar(const std::array<double, 16>& m);
// InvalidArgument naming the agent when an ego_T_agent is not a rigid transform about the
// vertical axis (rotation part orthonormal with determinant 1 and no roll or pitch, last row
// 0 0 0 1, within 1e-6).
Status ValidatePoses(const transport::FrameBatch& batch);

class DdsFrontend {
 public:
  struct Options {
    transport::DdsConfig dds;
    int workers = 2;  // runs processed in parallel
    std::string version = "dev";
    std::chrono::seconds abandon_after{600};  // a run without batches this long is failed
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
