// RunStore: the storage port of the tracking service. The service persists runs, their
// committed batches (per-frame rows, tracks and the input frames), and their evaluations through
// this interface and knows nothing of the database behind it; SqliteRunStore
// (sqlite_run_store.h) is the embedded implementation, and a client-server database gets its
// own class with its own migrations.
//
// The contract every implementation keeps (tests/storage/run_store_test.cpp checks SQLite's):
//   - a (run, batch) pair is committed at most once, all its frames, tracks and its input in ONE
//     transaction: either all are stored or none; a second commit of the pair returns
//     kAlreadyCommitted and changes nothing. A caller acknowledges a batch only after
//     CommitBatch returned, so an acknowledged batch is durable;
//   - a run has at most one row per (sequence, frame) and one track per (frame, track id);
//   - RunRow::frames equals the number of frame rows of the run;
//   - only a running run takes batches; FinishRun ends it once; ReopenRun sets an interrupted or
//     failed run back to running.
//
// Every error is a Status whose message says what was being done ("commit batch 3 of run 7:
// ..."). Codes: NotFound for a missing run, InvalidArgument for a bad argument or a violated
// constraint (including a run in the wrong status), Corruption for unreadable contents, IoError
// otherwise (a full disk, a lost connection).
//
// Thread safety: an implementation is thread-compatible (one caller at a time); the service
// serializes its calls.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"

namespace cdkf::storage {

// What a run is: stored once by BeginRun.
struct RunInfo {
  std::string name;              // human-chosen run name
  std::string preset;            // preset the config started from ("" if none)
  std::string config_json;       // the complete tracker configuration as JSON
  std::string dataset;           // data set / split the run reads
  std::string protocol = "3d";   // evaluation protocol ("ab3dmot" or "3d", as cdkf eval)
  std::string software_version;  // version of the software that ran it
  double iou = 0.25;             // [1] IoU threshold of the evaluation
  std::string owner;              // the client that began it ("" for in-process runs)
  std::string credential_sha256;  // SHA-256 (hex) of the run's credential ("" for none)

  friend bool operator==(const RunInfo&, const RunInfo&) = default;
};

// Stored as text: "running", "complete", "failed", "interrupted".
enum class RunStatus { kRunning, kComplete, kFailed, kInterrupted };

std::string_view RunStatusName(RunStatus status);
// InvalidArgument naming the text when it is none of the names above.
Result<RunStatus> ParseRunStatus(std::string_view text);

struct RunRow {
  int64_t id = 0;
  RunInfo info;
  RunStatus status = RunStatus::kRunning;
  std::string created;   // [UTC ISO-8601] e.g. "2024-05-01T12:34:56.789Z"
  std::string finished;  // [UTC ISO-8601] "" while not finished (and for interrupted runs)
  int64_t frames = 0;    // [count] frames committed so far
};

// One reported track of one frame.
struct TrackRow {
  std::string sequence;
  int frame = 0;
  int track_id = 0;
  Box3D box;
  double score = 0.0;  // [1] track confidence

  friend bool operator==(const TrackRow&, const TrackRow&) = default;
};

// One processed frame. tp/fp/fn/ids are -1 when the frame has no ground truth.
struct FrameRow {
  std::string sequence;
  int frame = 0;
  int detections = 0;                       // [count] detections over all agents
  int fused = 0;                            // [count] boxes after cross-agent fusion
  int tracks = 0;                           // [count] tracks reported
  int tp = -1, fp = -1, fn = -1, ids = -1;  // [count] or -1: no ground truth
  double processing_ms = 0.0;               // [ms] tracker time for the frame
  // REQUIRES (checked): each track row has this frame's sequence and frame.
  std::vector<TrackRow> track_rows;

  friend bool operator==(const FrameRow&, const FrameRow&) = default;
};

// A committed batch as stored: its number, frame count and the input frames it was given.
struct StoredBatch {
  int64_t batch = 0;
  int64_t frames = 0;
  bool has_input = false;  // false for batches committed under schema version 1
  std::string input;       // opaque bytes given to CommitBatch (server/frame_codec.h)
};

// What every store checks of a row it is given to commit: finite processing time and track
// values, counts that are counts (tp/fp/fn/ids: or -1), and every track row of the frame's own
// sequence and frame. InvalidArgument "<what>:
// ..." naming the field (or "<what> track N: belongs to S/F, not to its frame row").
Status ValidateFrameRow(const FrameRow& f, const std::string& what);
// ValidateFrameRow of every row ("<what>: frame S/F"), and no frame twice in the batch nor a
// track id twice in a frame: what CommitBatch checks before it writes, in every store, so that
// the refusal names the row whatever the database says of a constraint.
Status ValidateBatch(const std::vector<FrameRow>& frames, const std::string& what);
// InvalidArgument "<what>: <field> is not finite (v)" unless v is finite: what a store checks of
// every real it is given (a row's values, a run's IoU threshold).
Status CheckFinite(double v, const char* field, const std::string& what);

class RunStore {
 public:
  virtual ~RunStore() = default;

  // Stores a new run in status running with created = now (UTC); returns its id.
  virtual Result<int64_t> BeginRun(const RunInfo& info) = 0;

  enum class CommitResult { kCommitted, kAlreadyCommitted };

  // Commits all `frames` of batch `batch` of `run` (frames and their track rows) and `input`
  // (opaque bytes kept for a replay, server/frame_codec.h; may be empty) in one transaction; see
  // the contract above. The frame count so far is RunRow::frames (GetRun).
  // Errors: NotFound for an unknown run; InvalidArgument for a run that is not running, a
  // non-finite value, a track row of another frame, or a constraint violation (a (sequence,
  // frame) stored twice, a duplicate track id in a frame, a negative count).
  virtual Result<CommitResult> CommitBatch(int64_t run, int64_t batch,
                                           const std::vector<FrameRow>& frames,
                                           std::string_view input) = 0;
  Result<CommitResult> CommitBatch(int64_t run, int64_t batch,
                                   const std::vector<FrameRow>& frames) {
    return CommitBatch(run, batch, frames, {});
  }

  // The committed batches of `run` ordered by batch number. NotFound for an unknown run.
  virtual Result<std::vector<StoredBatch>> GetBatches(int64_t run) = 0;

  // Sets an interrupted or failed run back to running (finished and evaluation cleared), so its
  // writer can continue it. InvalidArgument naming the status for a running or complete run;
  // NotFound for an unknown run.
  virtual Status ReopenRun(int64_t run) = 0;

  // Ends a running run with `status` (not kRunning), finished = now (UTC), and its evaluation.
  virtual Status FinishRun(int64_t run, RunStatus status, const std::string& evaluation_json) = 0;

  // Runs ordered by id. `name_filter` keeps runs whose name contains it (case-sensitive),
  // `preset_filter` runs with exactly that preset, `status` runs in that status; empty/nullopt
  // filters keep everything.
  virtual Result<std::vector<RunRow>> ListRuns(const std::string& name_filter,
                                               const std::string& preset_filter,
                                               std::optional<RunStatus> status) = 0;
  Result<std::vector<RunRow>> ListRuns() { return ListRuns("", "", std::nullopt); }

  // NotFound naming the id when there is no such run.
  virtual Result<RunRow> GetRun(int64_t run) = 0;

  // The evaluation JSON given to FinishRun; NotFound when the run does not exist or has none.
  virtual Result<std::string> GetEvaluation(int64_t run) = 0;

  // Tracks of `sequence` (of one `frame` if given), ordered by frame, then track id.
  // NotFound for an unknown run; an unknown sequence gives an empty list.
  virtual Result<std::vector<TrackRow>> GetTracks(int64_t run, const std::string& sequence,
                                                  std::optional<int> frame) = 0;
  Result<std::vector<TrackRow>> GetTracks(int64_t run, const std::string& sequence) {
    return GetTracks(run, sequence, std::nullopt);
  }

  // Frame rows of `sequence` ordered by frame, without track_rows.
  virtual Result<std::vector<FrameRow>> GetFrames(int64_t run, const std::string& sequence) = 0;

  // The sequences `run` has frame rows of, sorted. NotFound for an unknown run.
  virtual Result<std::vector<std::string>> GetSequences(int64_t run) = 0;

  // Called by a server about once a second: a store shared by several servers renews this
  // server's claims on its runs and releases those of servers gone (PostgresRunStore's shared
  // mode); a store of one server has nothing to do.
  virtual Status Heartbeat() { return Status::Ok(); }
  // Whether several servers share the store: then a running run may be held by another server,
  // and ReopenRun also claims a running run whose holder's lease ran out.
  virtual bool Shared() const { return false; }
};

}  // namespace cdkf::storage
