// The mapping between the stores' rows and the port's structs (run_store.h), written once for
// SqliteRunStore and PostgresRunStore: the columns each struct is stored in, the order they are
// read in, and what BeginRun stores of a RunInfo. Internal to storage/.
//
// A row is read through a column reader `Row` with Text(col) -> std::string, Int64(col) ->
// int64_t, Double(col) -> double and Count(col) -> int, which read NULL as "", 0, 0.0 and -1
// (SQLite's Statement; the PostgreSQL store's PgRow).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/storage/run_store.h"

namespace cdkf::storage::internal {

// "run <id>", the name errors give a run.
std::string RunName(int64_t run);

// The columns of a run's row, in the order ReadRunRow reads them.
inline constexpr const char* kRunColumns =
    "id, name, preset, config_json, dataset, protocol, iou, software_version, status, created, "
    "finished, frames, owner, credential_sha256, client_version, source_commit, note, agents";

// A row of kRunColumns, without its tags (TagMerger). Corruption naming the run for a status
// that is none of RunStatusName's.
template <typename Row>
Result<RunRow> ReadRunRow(const Row& s) {
  RunRow r;
  r.id = s.Int64(0);
  r.info.name = s.Text(1);
  r.info.preset = s.Text(2);
  r.info.config_json = s.Text(3);
  r.info.dataset = s.Text(4);
  r.info.protocol = s.Text(5);
  r.info.iou = s.Double(6);
  r.info.software_version = s.Text(7);
  Result<RunStatus> status = ParseRunStatus(s.Text(8));
  if (!status.ok()) {
    return Status::Corruption("run " + std::to_string(r.id) + ": " + status.status().message());
  }
  r.status = *status;
  r.created = s.Text(9);
  r.finished = s.Text(10);
  r.frames = s.Int64(11);
  r.info.owner = s.Text(12);
  r.info.credential_sha256 = s.Text(13);
  r.info.client_version = s.Text(14);
  r.info.source_commit = s.Text(15);
  r.info.note = s.Text(16);
  r.info.agents_json = s.Text(17);
  return r;
}

// The tag rows (run_id, key, value) of some runs, ordered by run_id, merged into those runs in
// one pass.
class TagMerger {
 public:
  // Merges into the runs of `*runs` (any order), which must outlive the merger unchanged in size.
  explicit TagMerger(std::vector<RunRow>* runs);
  // The smallest and largest id of the runs. REQUIRES: at least one run.
  int64_t first_id() const { return by_id_.front()->id; }
  int64_t last_id() const { return by_id_.back()->id; }
  // Gives run `id` the tag; false once `id` is past the last run (no later row can match).
  bool Add(int64_t id, std::string key, std::string value);

 private:
  std::vector<RunRow*> by_id_;
  size_t at_ = 0;
};

// The columns of a frame's row (of a known sequence), in the order ReadFrameRow reads them.
inline constexpr const char* kFrameColumns =
    "frame, detections, fused, tracks, tp, fp, fn, ids, processing_ms";

// A row of kFrameColumns of `sequence`.
template <typename Row>
FrameRow ReadFrameRow(const Row& s, const std::string& sequence) {
  FrameRow f;
  f.sequence = sequence;
  f.frame = static_cast<int>(s.Int64(0));
  f.detections = static_cast<int>(s.Int64(1));
  f.fused = static_cast<int>(s.Int64(2));
  f.tracks = static_cast<int>(s.Int64(3));
  f.tp = s.Count(4);
  f.fp = s.Count(5);
  f.fn = s.Count(6);
  f.ids = s.Count(7);
  f.processing_ms = s.Double(8);
  return f;
}

// The columns of a track row in the table of schemas before the track blocks (the migration to
// track blocks reads them), in the order ReadLegacyTrackRow reads them.
inline constexpr const char* kLegacyTrackColumns =
    "t.sequence, t.frame, t.track_id, t.x, t.y, t.z, t.l, t.w, t.h, t.yaw, t.score, "
    "coalesce(t.type, 2)";

// A row whose columns `first`, `first` + 1, ... are kLegacyTrackColumns.
template <typename Row>
TrackRow ReadLegacyTrackRow(const Row& s, int first) {
  TrackRow t;
  t.sequence = s.Text(first);
  t.frame = static_cast<int>(s.Int64(first + 1));
  t.track_id = static_cast<int>(s.Int64(first + 2));
  t.box = Box3D{s.Double(first + 3), s.Double(first + 4), s.Double(first + 5), s.Double(first + 6),
                s.Double(first + 7), s.Double(first + 8), s.Double(first + 9)};
  t.score = s.Double(first + 10);
  t.type = static_cast<int>(s.Int64(first + 11));
  return t;
}

// What BeginRun stores of a RunInfo besides its tags: these columns of the run's row, from the
// values ForEachRunInfoValue gives in the same order.
inline constexpr const char* kRunInfoColumns =
    "name, preset, config_json, dataset, protocol, iou, software_version, owner, "
    "credential_sha256, client_version, source_commit, note, agents";
inline constexpr int kRunInfoValues = 13;

// Calls bind(i, value) for the i-th value (1-based) of kRunInfoColumns, a std::string or the
// double iou, and stops at the first error it returns.
template <typename Bind>
Status ForEachRunInfoValue(const RunInfo& info, Bind bind) {
  int i = 0;
  for (const std::string* v :
       {&info.name, &info.preset, &info.config_json, &info.dataset, &info.protocol}) {
    CDKF_RETURN_IF_ERROR(bind(++i, *v));
  }
  CDKF_RETURN_IF_ERROR(bind(++i, info.iou));
  for (const std::string* v :
       {&info.software_version, &info.owner, &info.credential_sha256, &info.client_version,
        &info.source_commit, &info.note, &info.agents_json}) {
    CDKF_RETURN_IF_ERROR(bind(++i, *v));
  }
  return Status::Ok();
}

// "<mark>first, <mark>first+1, ..." of `n` numbered parameters: "?1, ?2" (SQLite), "$1, $2"
// (PostgreSQL).
std::string Placeholders(char mark, int first, int n);

// What BeginRun checks of `info` before it writes: a finite iou and ValidateRunMetadata.
Status ValidateNewRun(const RunInfo& info, const std::string& what);
// The change that gives a new run its tags (its note is stored with its row).
RunMetadataChange InitialMetadata(const RunInfo& info);

}  // namespace cdkf::storage::internal
