// The service's own types, shared by TrackingService (tracking_service.h) and its parts
// (server/src: RunSession, RunRegistry, the request handlers): who calls (Caller), what a run is
// begun with (RunSpec), the service's limits, and what a batch, a begin and a resume return.
// Plain values; thread-compatible.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/storage/input_codec.h"
#include "cdkf/storage/run_store.h"

namespace cdkf::server {

class RunSession;

// Who sends a request that changes a run (tracking_service.h, "Ownership").
struct Caller {
  std::string client_id;   // the sender's DDS participant GUID ("" in process)
  std::string credential;  // the run credential it presents ("" for none)
  bool local = false;      // an in-process caller (tests, tools): may change any run
  // The sender's authenticated identity, "" when the server knows none (tracking_service.h,
  // "Ownership").
  std::string identity;
  static Caller Local() {
    Caller c;
    c.local = true;
    return c;
  }
  // The owner of a run this caller begins: "identity:<name>" for an identity, else the
  // participant GUID; "" in process.
  std::string OwnerKey() const;
};

// Whether an owner (Caller::OwnerKey) is an identity: then only that identity may change the run.
bool IsIdentityOwner(const std::string& owner);

struct RunSpec {
  std::string name;
  std::string preset = "cdkf";  // used when config_json is empty
  std::string config_json;      // a full or partial JSON configuration (dataset/config.h)
  std::string dataset;          // free-text description of the data
  // The protocol the run is reported in ("3d" or "ab3dmot"), stored with it. The per-frame
  // counts do not depend on it (evaluation.h); the stored evaluation holds both protocols.
  std::string protocol = "3d";
  double iou = 0.25;  // IoU threshold of matches
  // History metadata, stored as given (storage::RunInfo; ValidateRunMetadata).
  std::map<std::string, std::string> tags;
  std::string note;
  std::string client_version;
  std::string source_commit;
  std::string agents_json = "[]";  // the agents as the client named them (storage::RunInfo)
};

struct BatchAck {
  int64_t run = 0;
  int64_t batch = 0;
  bool duplicate = false;        // the batch had been committed before; nothing was redone
  int64_t frames_committed = 0;  // frames of the run stored so far
};

// Where a resumed run continues.
struct ResumePoint {
  int64_t run = 0;
  int64_t next_batch = 0;        // the number of the next batch to send
  int64_t frames_committed = 0;  // frames of the run stored so far
  std::string sequence;          // the last committed frame ("" and -1 when none)
  int frame = -1;
  bool replayed = false;  // false: the run was still in progress here and nothing was rebuilt
};

// Resource limits of the service (configuration; tracking_service.h, "Input policy"). Every
// cost of a request is bounded by one of them, or by a fixed bound on the length of a string
// (kMaxNameBytes and transport::ValidateFrameBatch's).
struct ServiceLimits {
  int max_agents_per_frame = 16;
  int max_boxes_per_frame = 1000;     // detections of all agents together
  int max_gt_boxes_per_frame = 1000;  // ground-truth boxes
  int max_frames_per_batch = 1024;
  int max_frames_per_run = 200000;  // what the evaluation of one run holds in memory
  // Ground-truth boxes and detections of one run (the evaluation holds them in memory; the
  // V2V4Real train split has 266,595 with both agents) and the longest its evaluation may take.
  int64_t max_boxes_per_run = 5000000;
  std::chrono::milliseconds max_evaluation_time{600000};
  int max_runs_in_flight = 64;  // runs begun and not yet ended
  int max_runs_per_client = 8;  // of those, per client (so one cannot take every slot)
  // A run that has taken no batch this long after its begin (or resume) is abandoned (the
  // shorter of this and the idle limit AbandonIdleRuns is given).
  std::chrono::seconds first_batch_within{30};
  // At the limit of runs in progress, a run that took batches may be given up to a client
  // holding fewer runs once it is idle this long (a batchless run at once; RunRegistry).
  std::chrono::seconds evictable_idle{10};
  // BeginRuns of one client (owner key): a token bucket of `begin_burst` tokens refilled at
  // `begins_per_minute` (0: no limit). In-process callers are not limited.
  int begins_per_minute = 600;
  int begin_burst = 32;
};

// The longest run name, preset name and data-set text BeginRun takes [bytes], and the longest
// configuration.
inline constexpr size_t kMaxNameBytes = 256;
inline constexpr size_t kMaxDatasetBytes = 4096;
inline constexpr size_t kMaxConfigBytes = 1 << 20;

// A begun run and its credential (shown to its owner only).
struct BegunRun {
  int64_t run = 0;
  std::string credential;
};

// A batch tracked and not yet committed, on its way from TrackingService::TrackBatch (which
// RunSession::Track fills) to CommitTracked (RunSession::Commit): a run's batches are committed
// in the order they were tracked.
struct TrackedBatch {
  int64_t run_id = 0;
  int64_t batch = 0;
  bool resend = false;  // a batch number tracked before: acknowledged once committed
  std::vector<storage::FrameRow> rows;
  storage::EncodedInput input;      // the frames, encoded for the store (storage/input_codec.h)
  std::shared_ptr<RunSession> run;  // the run that tracked it (set by TrackingService)
};

}  // namespace cdkf::server
