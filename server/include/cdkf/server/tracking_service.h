// TrackingService: the tracking server's logic without its transport. A run is begun with a
// preset or a full configuration; batches of multi-agent frames are tracked in order with that
// run's own CDKF pipeline, their per-frame rows, tracks and (when ground truth came with the
// frames) TP / FP / FN / IDS at the run's IoU threshold are committed to the run store in one
// transaction per batch, and only then acknowledged; ending a run evaluates it with AB3DMOT's
// metrics in both protocols, overall and per sequence, and stores the evaluation.
//
// Batches of a run are numbered 0, 1, 2, ...; a batch number already committed is acknowledged
// again without tracking it twice (a client's resend), a batch from the future is refused. A
// batch that fails to commit fails the run (its tracker has moved on). Runs are independent:
// each has its own tracker and lock, so runs proceed in parallel from several threads; the store
// is shared behind its own lock.
//
// Input policy: a batch with anything invalid — a non-finite number, a non-positive box size, a
// score outside [0, 1] (checked once, where the frames came in: ValidFrames, frames.h), more
// agents or boxes per frame or frames per batch than the limits, a frame index that is not the
// next one of its sequence (duplicate, missing or out of order), a sequence that already ended
// in this run (the service's policy, RunSession::Track) — is rejected whole with an
// InvalidArgument naming the field and the value; nothing of it is tracked or stored, the run
// stays running, and the client may send the corrected batch under the same number. Other runs
// are never affected.
//
// Resume: every committed batch stores its input frames with it (storage/input_codec.h), in the
// same transaction. ResumeRun rebuilds a run that a crash left interrupted (or that failed on a
// commit, e.g. a full disk) by replaying those frames through a new pipeline, checks that the
// replay reproduces the stored tracks (at the precision the store keeps them, track_codec.h) and
// per-frame counts exactly, reopens the run and tells the
// client where to continue; the continued run's tracks and evaluation equal an uninterrupted
// run's.
//
// The parts (server/README.md): a RunSession per run (its pipeline, counting, state and batch
// counters), the RunRegistry of runs in progress with its limit, the FailureLedger of failures
// the store has not taken yet, and the storage port (storage::RunStore) behind one lock. The
// service itself checks the policy of requests and wires the parts together.
//
// Ownership: a run belongs to the client that began it (Caller::client_id: the DDS front end puts
// the GUID of the participant that wrote the request there, not the client id it claims).
// BeginRun also returns the run's credential, 128 random bits the store keeps only as a SHA-256.
// A request that changes a run (a batch, EndRun, an abort, a resume) is accepted from its owner,
// or from another client that presents the credential (a resume from a new process takes the run
// over); every other client is refused, and reading runs stays open to all. Without DDS Security
// a process that reads the partition's traffic can copy a credential from a reply: ownership
// keeps careless and blind clients from each other's runs, DDS Security (transport/security/)
// keeps out a reader of the traffic. In-process callers (Caller::Local()) may
// change any run.
//
// With an authenticated identity (Caller::identity: the front end's client partitions under DDS
// Security grants) the run belongs to the identity, not to one process: any process of that
// identity may change it without the credential, and another identity may not, even with it.
//
// Thread-safe. Lock order, outermost first: a RunSession's tracking lock, its commit lock, the
// FailureLedger's, the store's; the RunRegistry's is taken alone (it only try-locks sessions).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/server/evaluation.h"
#include "cdkf/server/frames.h"
#include "cdkf/server/service_types.h"
#include "cdkf/status.h"
#include "cdkf/storage/run_store.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::server {

class RunRegistry;
class FailureLedger;
class RateLimiter;
class SharedStore;

class TrackingService {
 public:
  // Any store behind the storage port (the embedded default: storage::SqliteRunStore).
  explicit TrackingService(std::unique_ptr<storage::RunStore> store,
                           std::string software_version = "dev",
                           ServiceLimits limits = ServiceLimits());
  ~TrackingService();

  // Begins a run owned by `caller`.
  Result<BegunRun> BeginRun(const RunSpec& spec, const Caller& caller);
  Result<int64_t> BeginRun(const RunSpec& spec);  // in process
  // Frames built in-process are validated first (ValidateFrames, frames.h).
  Result<BatchAck> SubmitBatch(int64_t run, int64_t batch, const ValidFrames& frames,
                               const Caller& caller = Caller::Local());
  // Evaluates and completes the run; returns the evaluation JSON.
  Result<std::string> EndRun(int64_t run, const Caller& caller = Caller::Local());

  // SubmitBatch and EndRun in two halves, for a caller that pipelines them (the DDS front end
  // tracks a run's next batch while the previous one commits). TrackBatch checks and tracks a
  // batch (a run's batches in order, one at a time); CommitTracked commits it and returns its
  // acknowledgement; the batches of a run must be committed in the order they were tracked. A
  // resend (a batch number tracked before) is acknowledged by CommitTracked, i.e. after the
  // batches before it are committed; a batch tracked after one whose commit failed is refused.
  // EvaluateEnd evaluates the run (after its batches are tracked; the run takes no new batch
  // after it), FinishEnd stores the evaluation and completes the run (after they are committed).
  struct Ending {
    int64_t run_id = 0;
    std::string evaluation;
    std::shared_ptr<RunSession> run;
  };
  Result<TrackedBatch> TrackBatch(int64_t run, int64_t batch, const ValidFrames& frames,
                                  const Caller& caller = Caller::Local());
  Result<BatchAck> CommitTracked(TrackedBatch tracked);
  Result<Ending> EvaluateEnd(int64_t run, const Caller& caller = Caller::Local());
  Result<std::string> FinishEnd(Ending ending);
  // Ends a run in progress as aborted, or one that stopped (interrupted: its server stopped; or
  // failed by a commit that could not be stored) without replaying it. InvalidArgument for a
  // complete run or one aborted or abandoned before.
  Status AbortRun(int64_t run, const std::string& reason, const Caller& caller = Caller::Local());
  // Continues an interrupted or failed run (see the file comment), or reports where a run still
  // in progress stands. InvalidArgument for a complete run, a run whose stored batches cannot be
  // replayed (stored under schema 1) or the runs-in-flight limit; Corruption when the replay does
  // not reproduce the stored results (another software version or changed weights). A long
  // replay: the DDS front end runs it on the run's executor, not on a request thread.
  // A client other than the owner must present the run's credential and becomes its owner.
  Result<ResumePoint> ResumeRun(int64_t run, const Caller& caller = Caller::Local());

  // Queries (forwarded to the store).
  Result<std::vector<storage::RunRow>> ListRuns(const storage::RunFilter& filter);
  Result<std::vector<storage::RunRow>> ListRuns(
      const std::string& name = "", const std::string& preset = "",
      std::optional<storage::RunStatus> status = std::nullopt);
  Result<storage::RunRow> GetRun(int64_t run);
  Result<std::string> GetEvaluation(int64_t run);
  // The stored input frames of one sequence of a run from frame `first` on, in frame order, at
  // most `max_frames`; *next gets the frame after them (-1: none). NotFound for a run without
  // the sequence; InvalidArgument for a run stored without its inputs.
  Result<std::vector<storage::FrameInput>> GetInputs(int64_t run, const std::string& sequence,
                                                     int first, int max_frames, int* next);
  Result<std::vector<storage::TrackRow>> GetTracks(int64_t run, const std::string& sequence,
                                                   std::optional<int> frame = std::nullopt);
  // Changes a run's tags and note (storage::RunStore::UpdateRun) and returns it changed; deletes a
  // run that is not in progress (storage::RunStore::DeleteRun). Both are changes of the run: its
  // owner, or a client with its credential (Ownership above).
  Result<storage::RunRow> UpdateRun(int64_t run, const storage::RunMetadataChange& change,
                                    const Caller& caller = Caller::Local());
  Status DeleteRun(int64_t run, const Caller& caller = Caller::Local());
  // The number of runs that pass `filter`, ignoring its page (limit, offset).
  Result<int64_t> CountRuns(const storage::RunFilter& filter);
  // Runs currently held in memory (begun, not ended).
  std::vector<int64_t> ActiveRuns();
  // The estimated cost of evaluating `run` (RunSession::EvaluationCost) [box pairs]; 0 when it
  // is not in progress here.
  int64_t EvaluationCost(int64_t run) const;
  // Whether `run` is in progress on this server (its tracker in memory).
  bool HoldsRun(int64_t run) const;
  // Whether the store has `run` running: with a shared store, held by this or another server
  // (a run whose holder's lease ran out is interrupted within a second). A store read.
  bool RunningInStore(int64_t run);
  // The store's heartbeat (storage::RunStore::Heartbeat): leases of a shared database.
  Status Heartbeat();
  // Fails every run that has seen no BeginRun / SubmitBatch for longer than `max_idle` (a client
  // that died mid-run), and every run that took no batch within ServiceLimits::
  // first_batch_within of its begin: status failed with {"abandoned": ...} as its evaluation,
  // tracker memory freed; its owner's next batch or EndRun is told why. Returns the runs it
  // abandoned.
  std::vector<int64_t> AbandonIdleRuns(std::chrono::steady_clock::duration max_idle);
  // A run whose commit failed is marked failed in the database at once, but that write can fail
  // as well (a full disk refuses it like the commit). Until it is stored, queries (ListRuns,
  // GetRun, GetEvaluation) report the run as failed with its error from memory, a resume first
  // stores it, and this retries storing every such failure; it returns how many are still not
  // stored. The DDS front end calls it once a second.
  int RecordPendingFailures();

  // Fault injection for the tests of a long evaluation (tests/client/long_evaluation_test.cpp):
  // called with the run's id before every evaluation of an ending run. Not thread-safe against
  // running evaluations: set it before serving.
  void SetBeforeEvaluateHookForTesting(std::function<void(int64_t run)> hook) {
    before_evaluate_ = std::move(hook);
  }

 private:
  // Rebuilds an interrupted or failed run from its stored batches and checks the replay
  // reproduces what was stored.
  Result<std::shared_ptr<RunSession>> Replay(int64_t run_id, const Caller& caller,
                                             ResumePoint* point);
  // Aborts a run not in memory in the store (AbortRun).
  Status AbortStopped(int64_t run, const std::string& reason, const Caller& caller);
  // Ends a run in progress as aborted or abandoned.
  Status EndInProgress(int64_t run, bool abandoned, const std::string& reason,
                       const Caller& caller);
  // Room for a run of `owner` (RunRegistry::CheckRoom); at the limit, first ends the run the
  // fairness rule gives up.
  Status MakeRoom(const std::string& what, const std::string& owner);
  // Frees an ended run's memory, and returns a large run's freed heap to the system.
  void Release(RunSession& run);

  const ServiceLimits limits_;
  const std::string software_version_;
  const std::unique_ptr<SharedStore> store_;
  const std::unique_ptr<RunRegistry> runs_;
  const std::unique_ptr<FailureLedger> failures_;
  const std::unique_ptr<RateLimiter> begins_;     // BeginRuns per owner
  std::function<void(int64_t)> before_evaluate_;  // fault injection; null = nothing
};

}  // namespace cdkf::server
