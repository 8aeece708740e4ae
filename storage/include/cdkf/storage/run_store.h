// RunStore: the SQLite adapter that persists tracking runs, their per-frame rows, their tracks
// and their evaluations (schema/sql/*.sql, described field by field in schema/README.md).
//
// A RunStore owns one sqlite3 connection and is move-only. Open() creates the file if needed,
// applies the compiled-in migrations by PRAGMA user_version (each in its own transaction), and
// sets WAL, synchronous=NORMAL, foreign_keys=ON and a busy timeout on the connection. It then
// marks every run still in status "running" as "interrupted": Open assumes that it is the only
// writer, so a run left running can only belong to a process that died.
//
// Invariants kept by the schema and this class:
//   - a (run, batch) pair is committed at most once, all its frames and tracks in one transaction;
//   - a run has at most one row per (sequence, frame) and one track per (frame, track id);
//   - runs.frames equals the number of frame rows of the run.
//
// Every error is a Status whose message says what was being done and, for SQLite errors, carries
// sqlite3_errmsg ("commit batch 3 of run 7: insert frame 0001/12: UNIQUE constraint failed: ...").
// Codes: NotFound for a missing run, InvalidArgument for a bad argument or a violated constraint,
// Corruption for a file that is not a database (or unreadable contents), IoError otherwise.
//
// Thread safety: a RunStore is thread-compatible; use one from one thread at a time. Several
// RunStores (processes) may read one file concurrently thanks to WAL; writers wait up to
// kBusyTimeoutMs for each other.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"
#include "cdkf/storage/writer_gate.h"

struct sqlite3;

namespace cdkf::storage {

namespace internal {
struct StatementCache;  // run_store.cpp: the commit path's statements, prepared once
}  // namespace internal

// What a run is: stored once by BeginRun.
struct RunInfo {
  std::string name;              // human-chosen run name
  std::string preset;            // preset the config started from ("" if none)
  std::string config_json;       // the complete tracker configuration as JSON
  std::string dataset;           // data set / split the run reads
  std::string protocol = "3d";   // evaluation protocol ("ab3dmot" or "3d", as cdkf eval)
  std::string software_version;  // version of the software that ran it
  double iou = 0.25;             // [1] IoU threshold of the evaluation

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

struct OpenOptions {
  // Largest size the database may grow to, in bytes (PRAGMA max_page_count, rounded down to
  // whole pages); 0 = no limit. A write that would pass it fails like a full disk (SQLite code
  // 13, "database or disk is full") and changes nothing.
  int64_t max_size_bytes = 0;
  // SQLite's automatic WAL checkpoint (at 1,000 pages) runs inside the commit that crosses it
  // and makes that commit take 10-100 ms. A server turns it off and calls Checkpoint() from a
  // second connection on a background thread instead.
  bool auto_checkpoint = true;
  // Shared with a BackgroundCheckpointer of the same file so that its WAL restarts get a turn
  // between this connection's write transactions (writer_gate.h); null = none.
  std::shared_ptr<WriterGate> writer_gate;
};

// What a checkpoint did: frames in the WAL, and how many of them are now in the database.
struct CheckpointResult {
  int wal_frames = 0;
  int checkpointed_frames = 0;
  bool busy = false;  // another connection held a lock it needed: done only in part, or not at all
};

class RunStore {
 public:
  static constexpr int kBusyTimeoutMs = 5000;

  // The schema version this build knows (the number of schema/sql/NNN_*.sql files).
  static int KnownSchemaVersion();

  // Opens or creates the database at `path`; see the file comment. A file whose user_version
  // is newer than KnownSchemaVersion() is refused with an error naming both versions; a file
  // that is not a database gives an error naming the path; a file (or file system) that is
  // read-only gives an IoError that says so.
  static Result<RunStore> Open(const std::string& path, const OpenOptions& options = {});

  RunStore(RunStore&&) noexcept;
  RunStore& operator=(RunStore&&) noexcept;
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;
  ~RunStore();

  // Stores a new run in status running with created = now (UTC); returns its id.
  Result<int64_t> BeginRun(const RunInfo& info);

  enum class CommitResult { kCommitted, kAlreadyCommitted };

  // Commits all `frames` of batch `batch` of `run` (frames and their track rows) in ONE
  // transaction: either all are stored or none. Idempotent: a (run, batch) committed before
  // returns kAlreadyCommitted and changes nothing (the frames are not compared). The frame
  // count so far is RunRow::frames (GetRun).
  // Errors: NotFound for an unknown run; InvalidArgument for a run that is not running, a
  // non-finite value, a track row of another frame, or a constraint violation (a (sequence,
  // frame) stored twice, a duplicate track id in a frame, a negative count).
  // `input` (optional) is stored with the batch (table batch_inputs) for a later replay
  // (GetBatches).
  Result<CommitResult> CommitBatch(int64_t run, int64_t batch, const std::vector<FrameRow>& frames,
                                   std::string_view input = {});

  // The committed batches of `run` ordered by batch number. NotFound for an unknown run.
  Result<std::vector<StoredBatch>> GetBatches(int64_t run);

  // Sets an interrupted or failed run back to running (finished and evaluation cleared), so its
  // writer can continue it. InvalidArgument naming the status for a running or complete run;
  // NotFound for an unknown run.
  Status ReopenRun(int64_t run);

  // PRAGMA integrity_check: "ok", or SQLite's list of problems joined by "; ".
  Result<std::string> IntegrityCheck();

  // Fault injection for crash tests: called inside CommitBatch's transaction after every row is
  // written and just before COMMIT. Null (the default) = nothing.
  void SetBeforeCommitHookForTesting(std::function<void(int64_t run, int64_t batch)> hook);

  // Ends a running run with `status` (not kRunning), finished = now (UTC), and its evaluation.
  Status FinishRun(int64_t run, RunStatus status, const std::string& evaluation_json);

  // Runs ordered by id. `name_filter` keeps runs whose name contains it (case-sensitive),
  // `preset_filter` runs with exactly that preset, `status` runs in that status; empty/nullopt
  // filters keep everything.
  Result<std::vector<RunRow>> ListRuns(const std::string& name_filter = "",
                                       const std::string& preset_filter = "",
                                       std::optional<RunStatus> status = std::nullopt);

  // NotFound naming the id when there is no such run.
  Result<RunRow> GetRun(int64_t run);

  // The evaluation JSON given to FinishRun; NotFound when the run does not exist or has none.
  Result<std::string> GetEvaluation(int64_t run);

  // Tracks of `sequence` (of one `frame` if given), ordered by frame, then track id.
  // NotFound for an unknown run; an unknown sequence gives an empty list.
  Result<std::vector<TrackRow>> GetTracks(int64_t run, const std::string& sequence,
                                          std::optional<int> frame = std::nullopt);

  // A WAL checkpoint. Passive: copies the committed frames of the write-ahead log into the
  // database without blocking writers. A passive checkpoint never lets the WAL restart while a
  // writer commits back to back (the writer keeps appending to it), so `restart` waits for the
  // writer's current transaction, copies the rest and makes the next writer start the WAL from
  // its beginning (a stall of the writer about as long as one commit). Against a writer of the
  // same process, hold its WriterGate around a restart: SQLite's busy handler alone lets such a
  // writer keep the lock until it stops (writer_gate.h).
  Result<CheckpointResult> Checkpoint(bool restart = false);

  // Frame rows of `sequence` ordered by frame, without track_rows.
  Result<std::vector<FrameRow>> GetFrames(int64_t run, const std::string& sequence);

 private:
  struct Closer {
    void operator()(sqlite3* db) const;
  };
  RunStore(std::unique_ptr<sqlite3, Closer> db, std::shared_ptr<WriterGate> gate);

  // NotFound naming the id if `run` does not exist; `what` prefixes errors.
  Status CheckRunExists(int64_t run, const std::string& what);

  std::unique_ptr<sqlite3, Closer> db_;
  std::unique_ptr<internal::StatementCache> cache_;  // finalized before db_ closes
  std::shared_ptr<WriterGate> gate_;                 // null = none
  std::function<void(int64_t, int64_t)> before_commit_;
};

}  // namespace cdkf::storage
