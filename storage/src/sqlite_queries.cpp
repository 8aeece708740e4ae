// SqliteRunStore's queries (sqlite_run_store.h): runs listed, counted and read with their tags,
// evaluation, batches, frames and tracks.
#include <sqlite3.h>

#include "cdkf/storage/sqlite_run_store.h"
#include "cdkf/storage/track_codec.h"
#include "row_mapping.h"
#include "sqlite_statement.h"

namespace cdkf::storage {

namespace {

using internal::ReadRunRow;
using internal::RunName;
using internal::SqliteError;
using internal::Statement;
using internal::TagMerger;

// Merges the rows of `s`, (run_id, key, value) ordered by run_id, into `tags`' runs.
Status ReadTags(Statement& s, TagMerger& tags, const std::string& what) {
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what + ": tags"));
    if (!row || !tags.Add(s.Int64(0), s.Text(1), s.Text(2))) break;
  }
  return Status::Ok();
}

// The WHERE clause of a RunFilter: parameters 1-7 are the plain filters, each tag adds two (its
// key, and its value or NULL).
std::string RunFilterWhere(const RunFilter& filter) {
  std::string sql =
      " WHERE (?1 = '' OR instr(name, ?1) > 0) AND (?2 = '' OR preset = ?2) AND (?3 IS NULL OR "
      "status = ?3) AND (?4 = '' OR created >= ?4) AND (?5 = '' OR instr(dataset, ?5) > 0) AND "
      "(?6 = '' OR owner = ?6) AND id > ?7";
  for (size_t i = 0; i < filter.tags.size(); ++i) {
    const std::string k = std::to_string(8 + 2 * i), v = std::to_string(9 + 2 * i);
    sql += " AND EXISTS (SELECT 1 FROM run_tags t WHERE t.run_id = runs.id AND t.key = ?" + k +
           " AND (?" + v + " IS NULL OR t.value = ?" + v + "))";
  }
  return sql;
}

// Binds the parameters of RunFilterWhere; returns the next free parameter.
Result<int> BindRunFilter(Statement& s, const RunFilter& filter, const std::string& what) {
  CDKF_RETURN_IF_ERROR(s.Bind(1, filter.name, what));
  CDKF_RETURN_IF_ERROR(s.Bind(2, filter.preset, what));
  if (filter.status) {
    CDKF_RETURN_IF_ERROR(s.Bind(3, std::string(RunStatusName(*filter.status)), what));
  } else {
    CDKF_RETURN_IF_ERROR(s.BindNull(3, what));
  }
  CDKF_RETURN_IF_ERROR(s.Bind(4, filter.since, what));
  CDKF_RETURN_IF_ERROR(s.Bind(5, filter.dataset, what));
  CDKF_RETURN_IF_ERROR(s.Bind(6, filter.owner, what));
  CDKF_RETURN_IF_ERROR(s.Bind(7, filter.after_id, what));
  for (size_t i = 0; i < filter.tags.size(); ++i) {
    const int k = static_cast<int>(8 + 2 * i);
    CDKF_RETURN_IF_ERROR(s.Bind(k, filter.tags[i].first, what));
    if (filter.tags[i].second) {
      CDKF_RETURN_IF_ERROR(s.Bind(k + 1, *filter.tags[i].second, what));
    } else {
      CDKF_RETURN_IF_ERROR(s.BindNull(k + 1, what));
    }
  }
  return static_cast<int>(8 + 2 * filter.tags.size());
}

}  // namespace

Status SqliteRunStore::CheckRunExists(int64_t run, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(Statement s,
                        Statement::Prepare(db_.get(), "SELECT 1 FROM runs WHERE id = ?1", what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
  if (!row) return Status::NotFound(what + ": no run with id " + std::to_string(run));
  return Status::Ok();
}

Result<std::vector<RunRow>> SqliteRunStore::ListRuns(const RunFilter& filter) {
  const std::string what = "list runs";
  if (filter.limit < 0 || filter.offset < 0) {
    return Status::InvalidArgument(what + ": limit and offset must not be negative");
  }
  const int page = 8 + 2 * static_cast<int>(filter.tags.size());
  const std::string sql = std::string("SELECT ") + internal::kRunColumns + " FROM runs" +
                          RunFilterWhere(filter) + " ORDER BY id" +
                          (filter.descending ? " DESC" : "") + " LIMIT ?" + std::to_string(page) +
                          " OFFSET ?" + std::to_string(page + 1);
  CDKF_ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_.get(), sql, what));
  CDKF_ASSIGN_OR_RETURN(const int next, BindRunFilter(s, filter, what));
  CDKF_RETURN_IF_ERROR(s.Bind(next, filter.limit == 0 ? int64_t{-1} : filter.limit, what));
  CDKF_RETURN_IF_ERROR(s.Bind(next + 1, filter.offset, what));
  std::vector<RunRow> runs;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
    Result<RunRow> r = ReadRunRow(s);
    if (!r.ok()) return r.status().WithPrefix(what);
    runs.push_back(std::move(r).value());
  }
  if (runs.empty()) return runs;
  // The tags of the page's ids only.
  TagMerger tags(&runs);
  CDKF_ASSIGN_OR_RETURN(
      Statement t,
      Statement::Prepare(db_.get(),
                         "SELECT run_id, key, value FROM run_tags WHERE run_id BETWEEN ?1 AND ?2 "
                         "ORDER BY run_id, key",
                         what + ": tags"));
  CDKF_RETURN_IF_ERROR(t.Bind(1, tags.first_id(), what));
  CDKF_RETURN_IF_ERROR(t.Bind(2, tags.last_id(), what));
  CDKF_RETURN_IF_ERROR(ReadTags(t, tags, what));
  return runs;
}

Result<int64_t> SqliteRunStore::CountRuns(const RunFilter& filter) {
  const std::string what = "count runs";
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(db_.get(), "SELECT count(*) FROM runs" + RunFilterWhere(filter), what));
  CDKF_RETURN_IF_ERROR(BindRunFilter(s, filter, what).status());
  CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
  if (!row) return Status::Internal(what + ": count(*) returned no row");
  return s.Int64(0);
}

Result<RunRow> SqliteRunStore::GetRun(int64_t run) {
  const std::string what = "get " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(
          db_.get(), std::string("SELECT ") + internal::kRunColumns + " FROM runs WHERE id = ?1",
          what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
  if (!row) return Status::NotFound(what + ": no run with id " + std::to_string(run));
  Result<RunRow> r = ReadRunRow(s);
  if (!r.ok()) return r.status().WithPrefix(what);
  std::vector<RunRow> one{std::move(r).value()};
  TagMerger tags(&one);
  CDKF_ASSIGN_OR_RETURN(Statement t, Statement::Prepare(db_.get(),
                                                        "SELECT run_id, key, value FROM run_tags "
                                                        "WHERE run_id = ?1 ORDER BY key",
                                                        what + ": tags"));
  CDKF_RETURN_IF_ERROR(t.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(ReadTags(t, tags, what));
  return std::move(one.front());
}

Result<std::string> SqliteRunStore::GetEvaluation(int64_t run) {
  const std::string what = "get evaluation of " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(db_.get(), "SELECT evaluation_json FROM runs WHERE id = ?1", what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
  if (!row) return Status::NotFound(what + ": no run with id " + std::to_string(run));
  if (s.IsNull(0)) return Status::NotFound(what + ": the run has no evaluation (not finished)");
  return s.Text(0);
}

Result<std::vector<TrackRow>> SqliteRunStore::GetTracks(int64_t run, const std::string& sequence,
                                                        std::optional<int> frame) {
  const std::string what = "get tracks of " + RunName(run) + " sequence " + sequence;
  CDKF_RETURN_IF_ERROR(CheckRunExists(run, what));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(db_.get(),
                         "SELECT batch, data FROM track_blocks WHERE run_id = ?1 AND sequence = ?2 "
                         "AND (?3 IS NULL OR (first_frame <= ?3 AND last_frame >= ?3)) "
                         "ORDER BY first_frame, batch",
                         what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(s.Bind(2, sequence, what));
  if (frame) {
    CDKF_RETURN_IF_ERROR(s.Bind(3, static_cast<int64_t>(*frame), what));
  } else {
    CDKF_RETURN_IF_ERROR(s.BindNull(3, what));
  }
  std::vector<TrackRow> tracks;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
    CDKF_ASSIGN_OR_RETURN(
        std::vector<TrackRow> block,
        DecodeTrackBlock(s.Blob(1), sequence, what + ": batch " + std::to_string(s.Int64(0))));
    AppendTracks(std::move(block), frame, &tracks);
  }
  SortTracksByFrame(&tracks);
  return tracks;
}

Result<std::vector<FrameRow>> SqliteRunStore::GetFrames(int64_t run, const std::string& sequence) {
  const std::string what = "get frames of " + RunName(run) + " sequence " + sequence;
  CDKF_RETURN_IF_ERROR(CheckRunExists(run, what));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(db_.get(),
                         std::string("SELECT ") + internal::kFrameColumns +
                             " FROM frames WHERE run_id = ?1 AND sequence = ?2 ORDER BY frame",
                         what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(s.Bind(2, sequence, what));
  std::vector<FrameRow> frames;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
    frames.push_back(internal::ReadFrameRow(s, sequence));
  }
  return frames;
}

Result<std::vector<std::string>> SqliteRunStore::GetSequences(int64_t run) {
  const std::string what = "get the sequences of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(run, what));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(db_.get(),
                         "SELECT DISTINCT sequence FROM frames WHERE run_id = ?1 ORDER BY sequence",
                         what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  std::vector<std::string> out;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
    out.push_back(s.Text(0));
  }
  return out;
}

Result<InputStats> SqliteRunStore::GetInputStats() {
  const std::string what = "count the stored inputs";
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(db_.get(),
                         "SELECT count(*), coalesce(sum(length(data)), 0), coalesce(sum(refs), 0) "
                         "FROM input_objects",
                         what));
  CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
  if (!row) return Status::Internal(what + ": no row");
  return InputStats{s.Int64(0), s.Int64(1), s.Int64(2)};
}

Result<std::vector<StoredBatch>> SqliteRunStore::GetBatches(int64_t run) {
  const std::string what = "get batches of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(run, what));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(
          db_.get(),
          "SELECT b.batch, b.frames, i.manifest FROM batches b LEFT JOIN batch_inputs i "
          "ON i.run_id = b.run_id AND i.batch = b.batch WHERE b.run_id = ?1 ORDER BY b.batch",
          what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(
      Statement parts,
      Statement::Prepare(db_.get(),
                         "SELECT o.sha256, o.data FROM batch_parts p JOIN input_objects o ON "
                         "o.id = p.object_id WHERE p.run_id = ?1 AND p.batch = ?2 ORDER BY "
                         "p.position",
                         what));
  std::vector<StoredBatch> out;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
    StoredBatch b;
    b.batch = s.Int64(0);
    b.frames = s.Int64(1);
    b.has_input = !s.IsNull(2);
    if (b.has_input) {
      const std::string at = what + ": batch " + std::to_string(b.batch);
      std::vector<InputPart> stored;
      parts.Reset();
      CDKF_RETURN_IF_ERROR(parts.Bind(1, run, at));
      CDKF_RETURN_IF_ERROR(parts.Bind(2, b.batch, at));
      for (;;) {
        CDKF_ASSIGN_OR_RETURN(bool part, parts.Step(at + ": read its input parts"));
        if (!part) break;
        stored.push_back(InputPart{parts.Blob(0), parts.Blob(1)});
      }
      CDKF_ASSIGN_OR_RETURN(b.input, DecodeStoredInput(s.Blob(2), stored, at));
    }
    out.push_back(std::move(b));
  }
  return out;
}

}  // namespace cdkf::storage
