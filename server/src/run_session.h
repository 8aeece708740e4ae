// RunSession: one run in memory. It owns the run's pipeline (one per sequence, track ids carried
// across sequences), its per-frame counting, the inputs of its final evaluation, its state and
// the batch counters of its two halves:
//
//   tracking (track_mu_)  Track: a validated batch through the pipeline, into rows
//   commit   (commit_mu_) Commit: those rows into the store, in the order they were tracked
//
// so that a run's next batch is tracked while the previous one commits. Lock order: track_mu_,
// then commit_mu_, then the FailureLedger's, then the SharedStore's (tracking_service.h).
//
// States (State; what the store keeps of each in parentheses):
//   running    takes batches                                   (running)
//   ending     EndRun evaluated it; takes no more batches      (running)
//   complete   its evaluation is stored                        (complete)
//   failed     a commit failed: the tracker is ahead of the
//              store; ResumeRun rebuilds it                    (failed, or running until the
//                                                               FailureLedger stores it)
//   aborted    a client aborted it                             (failed, {"aborted": ...})
//   abandoned  no client activity for too long                 (failed, {"abandoned": ...})
// "interrupted" is a store status only: a run whose server died; ResumeRun rebuilds a session.
//
// Thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cdkf/mutex.h"
#include "cdkf/server/frames.h"
#include "cdkf/server/input_fingerprint.h"
#include "cdkf/server/service_types.h"
#include "cdkf/storage/input_codec.h"
#include "failure_ledger.h"
#include "shared_store.h"

namespace cdkf::server {

class RunSession {
 public:
  enum class State { kRunning, kEnding, kComplete, kFailed, kAborted, kAbandoned };
  static const char* StateName(State s);

  // `owner` is the client that began (or resumed) it; `credential_sha256` the digest of the
  // credential another client must present ("" for a run stored without one: any client may).
  RunSession(int64_t id, RunSpec spec, tracker::CdkfParams params, std::string owner,
             std::string credential_sha256);

  int64_t id() const { return id_; }
  const RunSpec& spec() const { return spec_; }

  // Checks the service's policy (the run's state, the batch number, the limits, the sequences'
  // frame order) and tracks the batch; see TrackingService's input policy. The batch's `run` is
  // left for the caller to set.
  Result<TrackedBatch> Track(int64_t batch, const ValidFrames& frames, const ServiceLimits& limits,
                             const Caller& caller) EXCLUDES(track_mu_, commit_mu_);

  // Commits a tracked batch (in the order tracked). A failed commit fails the run: it is put in
  // the ledger to be stored as failed.
  Result<BatchAck> Commit(TrackedBatch t, SharedStore& store, FailureLedger& ledger)
      EXCLUDES(commit_mu_);

  // The evaluation of the frames tracked so far; the run is ending from here on.
  Result<std::string> Evaluate(const Caller& caller, const ServiceLimits& limits)
      EXCLUDES(track_mu_, commit_mu_);
  // Stores the evaluation and completes the run; back to running if the store refuses.
  Status Complete(const std::string& evaluation_json, SharedStore& store) EXCLUDES(commit_mu_);
  // Ends the run as aborted or abandoned with `evaluation_json` stored as its evaluation. A run
  // that failed is ended even if the store refuses (its failure is in the ledger).
  Status End(State state, const std::string& evaluation_json, SharedStore& store,
             const Caller& caller) EXCLUDES(track_mu_, commit_mu_);

  // Where the run stands when it is still in progress (not failed); nullopt when it failed. A
  // caller other than the owner must hold the credential and becomes the owner.
  Result<std::optional<ResumePoint>> WhereItStands(SharedStore& store, const Caller& caller)
      EXCLUDES(track_mu_, commit_mu_);
  // Whether `caller` may change (and take over) a run of `owner` stored with `credential_sha256`:
  // a local caller, the owner, or, unless the owner is an identity, a caller with the credential.
  // The error names the run.
  static Status MayTakeOver(int64_t run, const std::string& owner,
                            const std::string& credential_sha256, const Caller& caller);

  // Rebuilding from the store (TrackingService::ResumeRun): tracks stored frames without any
  // check and returns their rows, then Replayed sets the counters as if they had been
  // committed. REQUIRES: a new session that nobody else uses yet.
  std::vector<storage::FrameRow> Replay(const std::vector<FrameInput>& frames) EXCLUDES(track_mu_);
  ResumePoint Replayed(int64_t batches, int64_t frames_stored) EXCLUDES(track_mu_, commit_mu_);

  // What the run is doing, for the deadlines and the fairness at the limit of runs in progress
  // (RunRegistry); nullopt while it is busy (tracking, evaluating, ending).
  struct Activity {
    double idle_s = 0;        // [s] since its owner's last batch, EndRun or resume (or its begin)
    bool took_batch = false;  // a batch was tracked (or replayed): it is not a batchless squatter
  };
  std::optional<Activity> CurrentActivity() EXCLUDES(track_mu_);

  // What its evaluation costs, estimated from what it holds: its ground-truth boxes and
  // detections plus, per frame, ground-truth boxes times tracks (the pairs the matching of every
  // frame compares) [box pairs].
  int64_t EvaluationCost() const EXCLUDES(track_mu_);
  // Ground-truth boxes and detections the run holds for its evaluation.
  int64_t BoxesHeld() const EXCLUDES(track_mu_);
  // Frees the tracker and the evaluation input of a run that ended (its session may still be
  // referenced by a job in flight, which then finds the run ended).
  void ReleaseMemory() EXCLUDES(track_mu_);

 private:
  std::vector<storage::FrameRow> TrackFrames(const std::vector<FrameInput>& frames)
      REQUIRES(track_mu_);
  Status CheckPolicy(const std::string& what, const ValidFrames& frames,
                     const ServiceLimits& limits) const REQUIRES(track_mu_);
  void Touch() REQUIRES(track_mu_) { last_activity_ = std::chrono::steady_clock::now(); }
  std::string FailedText() const REQUIRES(commit_mu_);
  // OK for the owner, a local caller, or a caller with the credential (who becomes the owner
  // when `take_over`); InvalidArgument "<what>: run N belongs to another client ..." otherwise.
  Status Authorize(const Caller& caller, const std::string& what, bool take_over)
      REQUIRES(commit_mu_);

  const int64_t id_;
  const RunSpec spec_;
  const tracker::CdkfParams params_;
  const std::string credential_sha256_;

  // The tracking half. The evaluation input holds frames relative to their sequence's first frame,
  // so its memory follows the frames present, not their indices.
  mutable Mutex track_mu_ ACQUIRED_BEFORE(commit_mu_);
  std::unique_ptr<tracker::PerClassPipeline> pipeline_ GUARDED_BY(track_mu_);
  std::string sequence_ GUARDED_BY(track_mu_);  // sequence of the pipeline
  int first_frame_ GUARDED_BY(track_mu_) = 0;   // its first frame in this run
  int last_frame_ GUARDED_BY(track_mu_) = -1;   // last frame tracked in that sequence
  int64_t frames_tracked_ GUARDED_BY(track_mu_) = 0;
  // Ground-truth boxes and detections tracked: a bound of what the evaluation input holds (the
  // tracked boxes are fewer than the detections).
  int64_t boxes_tracked_ GUARDED_BY(track_mu_) = 0;
  int64_t pairs_tracked_ GUARDED_BY(track_mu_) = 0;  // per frame ground-truth boxes x tracks
  std::set<std::string> finished_sequences_ GUARDED_BY(track_mu_);
  int next_track_id_ GUARDED_BY(track_mu_) = 1;
  int64_t next_batch_ GUARDED_BY(track_mu_) = 0;         // the next batch to track
  std::map<int, int> last_match_ GUARDED_BY(track_mu_);  // ID-switch state of the sequence
  std::vector<eval::SequenceData> eval_input_ GUARDED_BY(track_mu_);  // per sequence, in order
  InputFingerprint input_ GUARDED_BY(track_mu_);  // what the run received: the evaluation's input
  // The sequences with a frame that carries ground truth: the ones evaluated.
  std::set<std::string> labelled_sequences_ GUARDED_BY(track_mu_);
  std::chrono::steady_clock::time_point last_activity_ GUARDED_BY(track_mu_) =
      std::chrono::steady_clock::now();

  // The commit half.
  mutable Mutex commit_mu_;
  State state_ GUARDED_BY(commit_mu_) = State::kRunning;
  std::string owner_ GUARDED_BY(commit_mu_);
  std::string failure_ GUARDED_BY(commit_mu_);  // the failed commit's error
  int64_t batches_committed_ GUARDED_BY(commit_mu_) = 0;
  int64_t frames_committed_ GUARDED_BY(commit_mu_) = 0;    // frames of the run in the store
  std::string committed_sequence_ GUARDED_BY(commit_mu_);  // last committed frame ("", -1: none)
  int committed_frame_ GUARDED_BY(commit_mu_) = -1;
};

}  // namespace cdkf::server
