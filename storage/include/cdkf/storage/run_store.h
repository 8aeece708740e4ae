// RunStore: the storage port of the tracking service. The service persists runs, their
// committed batches (per-frame rows, tracks and the input frames), and their evaluations through
// this interface and knows nothing of the database behind it; SqliteRunStore
// (sqlite_run_store.h) is the embedded implementation, and a client-server database gets its
// own class with its own migrations.
//
// The contract every implementation keeps (tests/storage/run_store_contract_test.cpp checks it
// of both stores):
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
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"
#include "cdkf/storage/input_codec.h"
#include "cdkf/storage/run_input.h"

namespace cdkf::storage {

// What a run is: stored once by BeginRun.
struct RunInfo {
  std::string name;               // human-chosen run name
  std::string preset;             // preset the config started from ("" if none)
  std::string config_json;        // the complete tracker configuration as JSON
  std::string dataset;            // data set / split the run reads
  std::string protocol = "3d";    // evaluation protocol ("ab3dmot" or "3d", as cdkf eval)
  std::string software_version;   // version of the software that ran it
  double iou = 0.25;              // [1] IoU threshold of the evaluation
  std::string owner;              // the client that began it ("" for in-process runs)
  std::string credential_sha256;  // SHA-256 (hex) of the run's credential ("" for none)
  // Where it came from: the version of the client that submitted it, and the git commit of the
  // client's working directory ("<40 hex>", "+dirty" appended for uncommitted changes; "" when
  // not in a git checkout or unknown).
  std::string client_version;
  std::string source_commit;
  // The agents it ran on, as the client named them: a JSON array of {"name", "folder" (as
  // given), "absolute"} (ValidateRunMetadata bounds its size; the server checks its shape).
  std::string agents_json = "[]";
  // The run's history metadata: tags KEY=VALUE (ValidateTag) and a free-text note. Given at
  // BeginRun and changed afterwards by UpdateRun; everything above is stored once.
  std::map<std::string, std::string> tags;
  std::string note;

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

// The limits of a run's metadata: a tag key is 1-64 of [A-Za-z0-9_.-] starting with a letter or
// digit; a value at most 256 bytes and a note at most 4096, without control characters other
// than a note's newlines and tabs. InvalidArgument "<what>: tag <key>: ..." naming what is wrong.
inline constexpr size_t kMaxTagKeyBytes = 64;
inline constexpr size_t kMaxTagValueBytes = 256;
inline constexpr size_t kMaxNoteBytes = 4096;
inline constexpr size_t kMaxTagsPerRun = 64;
// The longest agents record of a run (RunInfo::agents_json) [bytes]: 16 agents with folders of
// a few hundred bytes each.
inline constexpr size_t kMaxAgentsJsonBytes = 32768;
Status ValidateTag(const std::string& key, const std::string& value, const std::string& what);
Status ValidateNote(const std::string& note, const std::string& what);

// A change of a run's metadata (RunStore::UpdateRun): tags set (added or replaced), tags removed
// (a key it does not have is no error), and the note replaced when given.
struct RunMetadataChange {
  std::map<std::string, std::string> set_tags;
  std::vector<std::string> remove_tags;
  std::optional<std::string> note;
};
// What BeginRun checks of a new run's metadata: at most kMaxTagsPerRun tags, each ValidateTag,
// the note ValidateNote, and client_version and source_commit at most 256 printable bytes.
Status ValidateRunMetadata(const RunInfo& info, const std::string& what);
// ValidateTag of each tag set, each key removed and ValidateNote of the note.
Status ValidateChange(const RunMetadataChange& change, const std::string& what);

// Which runs ListRuns returns; every field empty keeps every run.
struct RunFilter {
  std::string name;    // the name contains it (case-sensitive, no wildcards)
  std::string preset;  // exactly this preset
  std::optional<RunStatus> status;
  std::string since;    // [UTC ISO-8601 as RunRow::created] created at or after it
  std::string dataset;  // the data set contains it
  // Each tag: the run has the key, with exactly this value when one is given.
  std::vector<std::pair<std::string, std::optional<std::string>>> tags;
  std::string owner;     // exactly this owner (RunInfo::owner); "" = any
  int64_t after_id = 0;  // only ids above it (a scan in pages of ids)
  // The page, in the store: by id, newest first when `descending`; `offset` runs skipped, at
  // most `limit` returned (0 = all). CountRuns ignores them.
  bool descending = false;
  int64_t limit = 0;
  int64_t offset = 0;
};

// One reported track of one frame.
struct TrackRow {
  std::string sequence;
  int frame = 0;
  int track_id = 0;
  Box3D box;
  double score = 0.0;  // [1] track confidence
  int type = 2;        // the track's object class, as AB3DMOT's ids: 1 pedestrian, 2 car, 3 cyclist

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
  bool has_input = false;         // false for a batch committed without one (or under schema 1)
  std::vector<FrameInput> input;  // the frames given to CommitBatch, bit for bit
};

// What the stored inputs take: the distinct parts kept (input_codec.h), their stored bytes, and
// the batches' references to them (a part shared by two runs: one part, two references).
struct InputStats {
  int64_t parts = 0;
  int64_t bytes = 0;
  int64_t references = 0;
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
  // (the batch's input frames, kept for a replay, encoded by EncodeInput; null: none) in one
  // transaction; see the contract above. The frame count so far is RunRow::frames (GetRun).
  // Errors: NotFound for an unknown run; InvalidArgument for a run that is not running, a
  // non-finite value, a track row of another frame, or a constraint violation (a (sequence,
  // frame) stored twice, a duplicate track id in a frame, a negative count).
  virtual Result<CommitResult> CommitBatch(int64_t run, int64_t batch,
                                           const std::vector<FrameRow>& frames,
                                           const EncodedInput* input) = 0;
  Result<CommitResult> CommitBatch(int64_t run, int64_t batch,
                                   const std::vector<FrameRow>& frames) {
    return CommitBatch(run, batch, frames, nullptr);
  }
  Result<CommitResult> CommitBatch(int64_t run, int64_t batch, const std::vector<FrameRow>& frames,
                                   const std::vector<FrameInput>& input) {
    const EncodedInput encoded = EncodeInput(input);
    return CommitBatch(run, batch, frames, &encoded);
  }

  // The committed batches of `run` ordered by batch number, each with its input frames decoded.
  // NotFound for an unknown run; Corruption naming the batch when a stored input does not decode
  // (a part whose bytes do not hash to its address, a truncated encoding).
  virtual Result<std::vector<StoredBatch>> GetBatches(int64_t run) = 0;

  // Sets an interrupted or failed run back to running (finished and evaluation cleared), so its
  // writer can continue it. InvalidArgument naming the status for a running or complete run;
  // NotFound for an unknown run.
  virtual Status ReopenRun(int64_t run) = 0;

  // Ends a running run with `status` (not kRunning), finished = now (UTC), and its evaluation.
  virtual Status FinishRun(int64_t run, RunStatus status, const std::string& evaluation_json) = 0;

  // The runs that pass `filter` (RunFilter), ordered by id (descending if asked), the page it
  // asks for, with their tags and note.
  virtual Result<std::vector<RunRow>> ListRuns(const RunFilter& filter) = 0;
  // How many runs pass `filter`, whatever its page.
  virtual Result<int64_t> CountRuns(const RunFilter& filter) = 0;
  Result<std::vector<RunRow>> ListRuns(const std::string& name_filter,
                                       const std::string& preset_filter,
                                       std::optional<RunStatus> status) {
    RunFilter f;
    f.name = name_filter;
    f.preset = preset_filter;
    f.status = status;
    return ListRuns(f);
  }
  Result<std::vector<RunRow>> ListRuns() { return ListRuns(RunFilter{}); }

  // Changes a run's tags and note (RunMetadataChange), in any status, in one transaction.
  // InvalidArgument for a bad tag or note (ValidateChange) or more than kMaxTagsPerRun tags;
  // NotFound for an unknown run.
  virtual Status UpdateRun(int64_t run, const RunMetadataChange& change) = 0;

  // Deletes a run that is not running with everything of it: frames, tracks, batches, inputs,
  // tags, evaluation. InvalidArgument for a running run; NotFound for an unknown run.
  virtual Status DeleteRun(int64_t run) = 0;

  // NotFound naming the id when there is no such run.
  virtual Result<RunRow> GetRun(int64_t run) = 0;

  // The evaluation JSON given to FinishRun; NotFound when the run does not exist or has none.
  virtual Result<std::string> GetEvaluation(int64_t run) = 0;

  // Tracks of `sequence` (of one `frame` if given), ordered by frame, then in the order of the
  // frame's FrameRow::track_rows when it was committed (the tracker's output order; rows stored
  // before the store kept it: by track id).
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

  // The stored inputs' parts, bytes and references (InputStats).
  virtual Result<InputStats> GetInputStats() = 0;

  // Called by a server about once a second: a store shared by several servers renews this
  // server's claims on its runs and releases those of servers gone (PostgresRunStore's shared
  // mode); a store of one server has nothing to do.
  virtual Status Heartbeat() { return Status::Ok(); }
  // Whether several servers share the store: then a running run may be held by another server,
  // and ReopenRun also claims a running run whose holder's lease ran out.
  virtual bool Shared() const { return false; }
};

// RunStore::GetTracks, where no track is an error when the run has no such sequence or frame:
// NotFound naming what it has ("run 3 has no sequence '0009'; it has 0000, 0001"); a frame it
// has without any track is an empty answer. What `cdkf tracks` answers, from a server or a file.
Result<std::vector<TrackRow>> GetTracksOrWhy(RunStore& store, int64_t run,
                                             const std::string& sequence, std::optional<int> frame);

// A page of the input frames of `sequence` in `batches` (RunStore::GetBatches of run `run`): its
// frames from `first` on, in frame order, at most `max_frames`; *next gets the frame after them
// (-1: none). NotFound when no batch has a frame of the sequence, InvalidArgument naming a batch
// stored without its input. What the inputs request answers, from a server or a file.
Result<std::vector<FrameInput>> InputsOfSequence(const std::vector<StoredBatch>& batches,
                                                 int64_t run, const std::string& sequence,
                                                 int first, int max_frames, int* next);

}  // namespace cdkf::storage
