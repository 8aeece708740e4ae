// SqliteRunStore's writes (sqlite_run_store.h): a run begun, changed, deleted, reopened and
// finished, and a batch committed.
#include "sqlite_writes.h"

#include <sqlite3.h>

#include "cdkf/storage/sqlite_run_store.h"
#include "cdkf/storage/track_codec.h"
#include "row_mapping.h"
#include "sqlite_statement.h"

namespace cdkf::storage {
namespace internal {

Status InsertInput(sqlite3* db, StatementCache& cache, int64_t run, int64_t batch,
                   const EncodedInput& input, const std::string& what) {
  using Sql = StatementCache::Sql;
  for (size_t k = 0; k < input.parts.size(); ++k) {
    const InputPart& part = input.parts[k];
    const std::string at = what + ": input part " + std::to_string(k);
    int64_t id = 0;
    {
      CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db, cache, Sql::kFindObject, at));
      CDKF_RETURN_IF_ERROR(s.BindBlob(1, part.sha256, at));
      CDKF_ASSIGN_OR_RETURN(bool found, s.Step(at + ": look up"));
      if (found) id = s.Int64(0);
    }
    if (id == 0) {  // stored by no batch yet
      CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db, cache, Sql::kInsertObject, at));
      CDKF_RETURN_IF_ERROR(s.BindBlob(1, part.sha256, at));
      CDKF_RETURN_IF_ERROR(s.BindBlob(2, part.data, at));
      CDKF_RETURN_IF_ERROR(s.Run(at + ": insert"));
      id = sqlite3_last_insert_rowid(db);
    }
    CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db, cache, Sql::kInsertPart, at));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, at));
    CDKF_RETURN_IF_ERROR(s.Bind(2, batch, at));
    CDKF_RETURN_IF_ERROR(s.Bind(3, static_cast<int64_t>(k), at));
    CDKF_RETURN_IF_ERROR(s.Bind(4, id, at));
    CDKF_RETURN_IF_ERROR(s.Run(at + ": count"));
  }
  CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db, cache, Sql::kInsertInput, what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(s.Bind(2, batch, what));
  CDKF_RETURN_IF_ERROR(s.BindBlob(3, input.manifest, what));
  return s.Run(what + ": insert the input's manifest");
}

Status InsertTrackBlocks(sqlite3* db, StatementCache& cache, int64_t run, int64_t batch,
                         const std::vector<TrackBlock>& blocks, const std::string& what) {
  for (const TrackBlock& b : blocks) {
    const std::string at = what + ": insert the tracks of sequence " + b.sequence;
    CDKF_ASSIGN_OR_RETURN(Statement s,
                          CachedStatement(db, cache, StatementCache::kInsertBlock, at));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, at));
    CDKF_RETURN_IF_ERROR(s.Bind(2, batch, at));
    CDKF_RETURN_IF_ERROR(s.Bind(3, b.sequence, at));
    CDKF_RETURN_IF_ERROR(s.Bind(4, static_cast<int64_t>(b.first_frame), at));
    CDKF_RETURN_IF_ERROR(s.Bind(5, static_cast<int64_t>(b.last_frame), at));
    CDKF_RETURN_IF_ERROR(s.Bind(6, b.tracks, at));
    CDKF_RETURN_IF_ERROR(s.BindBlob(7, b.data, at));
    CDKF_RETURN_IF_ERROR(s.Run(at));
  }
  return Status::Ok();
}

}  // namespace internal

namespace {

using internal::CachedMultiInsert;
using internal::CachedStatement;
using internal::RunName;
using internal::SqliteError;
using internal::Statement;
using internal::StatementCache;
using internal::Transaction;

// Inserts rows [0, n) of `table`: chunks of 32, 16, ... 1 rows, each one statement.
// bind(statement, first parameter - 1, row) binds a row and returns SQLite's code. A chunk that
// fails is undone by SQLite (the statement's changes only) and its rows are inserted one by one,
// so the error names its row: fail(code, row) builds it. When the failure ended the
// transaction as well (SQLite does so for some errors, e.g. a full disk), nothing is retried
// outside it: the chunk's first row is named.
template <typename Bind, typename Fail>
Status InsertRows(sqlite3* db, StatementCache& cache, StatementCache::MultiTable table, size_t n,
                  Bind bind, Fail fail, const std::string& what) {
  using C = StatementCache;
  size_t next = 0;
  while (next < n) {
    int log2 = C::kMaxLog2;
    while ((size_t{1} << log2) > n - next) --log2;
    const size_t rows = size_t{1} << log2;
    CDKF_ASSIGN_OR_RETURN(Statement st, CachedMultiInsert(db, cache, table, log2, what));
    st.ResetKeepBindings();
    int rc = SQLITE_OK;
    for (size_t r = 0; r < rows && rc == SQLITE_OK; ++r)
      rc = bind(st, static_cast<int>(r) * C::kParamsPerRow[table], next + r);
    if (rc == SQLITE_OK) rc = st.RunRaw();
    if (rc != SQLITE_DONE) {
      if (rows == 1 || sqlite3_get_autocommit(db) != 0) return fail(rc, next);
      CDKF_ASSIGN_OR_RETURN(Statement one, CachedMultiInsert(db, cache, table, 0, what));
      for (size_t r = next; r < next + rows; ++r) {
        one.ResetKeepBindings();
        int orc = bind(one, 0, r);
        if (orc == SQLITE_OK) orc = one.RunRaw();
        if (orc != SQLITE_DONE) return fail(orc, r);
      }
    }
    next += rows;
  }
  return Status::Ok();
}

// Current UTC time in ISO-8601 with milliseconds, from SQLite's clock.
constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

// InvalidArgument "<what>: the run is <its status><why>" for a run that an UPDATE guarded by its
// status left as it was (or GetRun's error: a missing run).
Status RefusedForItsStatus(SqliteRunStore& store, int64_t run, const std::string& what,
                           const std::string& why) {
  Result<RunRow> row = store.GetRun(run);
  if (!row.ok()) return row.status().WithPrefix(what);
  return Status::InvalidArgument(what + ": the run is " + std::string(RunStatusName(row->status)) +
                                 why);
}

}  // namespace

Result<int64_t> SqliteRunStore::BeginRun(const RunInfo& info) {
  const std::string what = "begin run \"" + info.name + "\"";
  CDKF_RETURN_IF_ERROR(internal::ValidateNewRun(info, what));
  CDKF_RETURN_IF_ERROR(CheckRoomOnDisk(what));
  CDKF_ASSIGN_OR_RETURN(Transaction tx,
                        Transaction::Begin(db_.get(), what, gate_.get(), cache_.get()));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(db_.get(),
                         std::string("INSERT INTO runs (") + internal::kRunInfoColumns +
                             ", status, created) VALUES (" +
                             internal::Placeholders('?', 1, internal::kRunInfoValues) +
                             ", 'running', " + kNow + ")",
                         what));
  CDKF_RETURN_IF_ERROR(internal::ForEachRunInfoValue(
      info, [&](int i, const auto& v) { return s.Bind(i, v, what); }));
  CDKF_RETURN_IF_ERROR(s.Run(what));
  const auto id = static_cast<int64_t>(sqlite3_last_insert_rowid(db_.get()));
  CDKF_RETURN_IF_ERROR(WriteMetadata(id, internal::InitialMetadata(info), what));
  CDKF_RETURN_IF_ERROR(tx.Commit(what));
  return id;
}

Status SqliteRunStore::WriteMetadata(int64_t run, const RunMetadataChange& change,
                                     const std::string& what) {
  for (const auto& [key, value] : change.set_tags) {
    CDKF_ASSIGN_OR_RETURN(
        Statement s, Statement::Prepare(db_.get(),
                                        "INSERT INTO run_tags (run_id, key, value) VALUES (?1, "
                                        "?2, ?3) ON CONFLICT (run_id, key) DO UPDATE SET "
                                        "value = excluded.value",
                                        what));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
    CDKF_RETURN_IF_ERROR(s.Bind(2, key, what));
    CDKF_RETURN_IF_ERROR(s.Bind(3, value, what));
    CDKF_RETURN_IF_ERROR(s.Run(what + ": tag " + key));
  }
  for (const std::string& key : change.remove_tags) {
    CDKF_ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(db_.get(), "DELETE FROM run_tags WHERE run_id = ?1 AND key = ?2", what));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
    CDKF_RETURN_IF_ERROR(s.Bind(2, key, what));
    CDKF_RETURN_IF_ERROR(s.Run(what + ": remove tag " + key));
  }
  if (change.note) {
    CDKF_ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(db_.get(), "UPDATE runs SET note = ?2 WHERE id = ?1", what));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
    CDKF_RETURN_IF_ERROR(s.Bind(2, *change.note, what));
    CDKF_RETURN_IF_ERROR(s.Run(what + ": note"));
  }
  CDKF_ASSIGN_OR_RETURN(
      Statement count,
      Statement::Prepare(db_.get(), "SELECT count(*) FROM run_tags WHERE run_id = ?1", what));
  CDKF_RETURN_IF_ERROR(count.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(bool row, count.Step(what));
  if (row && count.Int64(0) > static_cast<int64_t>(kMaxTagsPerRun)) {
    return Status::InvalidArgument(what + ": the run would have " + std::to_string(count.Int64(0)) +
                                   " tags, more than " + std::to_string(kMaxTagsPerRun));
  }
  return Status::Ok();
}

Status SqliteRunStore::UpdateRun(int64_t run, const RunMetadataChange& change) {
  const std::string what = "update " + RunName(run);
  CDKF_RETURN_IF_ERROR(ValidateChange(change, what));
  CDKF_ASSIGN_OR_RETURN(Transaction tx,
                        Transaction::Begin(db_.get(), what, gate_.get(), cache_.get()));
  CDKF_RETURN_IF_ERROR(CheckRunExists(run, what));
  CDKF_RETURN_IF_ERROR(WriteMetadata(run, change, what));
  return tx.Commit(what);
}

Status SqliteRunStore::DeleteRun(int64_t run) {
  const std::string what = "delete " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(Transaction tx,
                        Transaction::Begin(db_.get(), what, gate_.get(), cache_.get()));
  CDKF_ASSIGN_OR_RETURN(RunRow row, GetRun(run));
  if (row.status == RunStatus::kRunning) {
    return Status::InvalidArgument(what + ": the run is running; abort it first");
  }
  // The tables' foreign keys cascade from runs: batches, inputs, frames, tracks and tags go too.
  CDKF_ASSIGN_OR_RETURN(Statement s,
                        Statement::Prepare(db_.get(), "DELETE FROM runs WHERE id = ?1", what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(s.Run(what));
  return tx.Commit(what);
}

Result<SqliteRunStore::CommitResult> SqliteRunStore::CommitBatch(
    int64_t run, int64_t batch, const std::vector<FrameRow>& frames, const EncodedInput* input) {
  const std::string what = "commit batch " + std::to_string(batch) + " of " + RunName(run);
  CDKF_RETURN_IF_ERROR(ValidateBatch(frames, what));
  // Encoded before the write lock is taken: the writer holds it only to store the blocks.
  const std::vector<TrackBlock> blocks = EncodeTrackBlocks(frames);
  sqlite3* db = db_.get();
  CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(db, what, gate_.get(), cache_.get()));

  using Sql = internal::StatementCache::Sql;
  // Checked inside the transaction so that a concurrent writer cannot slip in between.
  {
    CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db, *cache_, Sql::kBatchLookup, what));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
    CDKF_RETURN_IF_ERROR(s.Bind(2, batch, what));
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what + ": look up run"));
    if (!row) return Status::NotFound(what + ": no run with id " + std::to_string(run));
    if (s.Int64(1) != 0) return CommitResult::kAlreadyCommitted;  // tx rolls back: no change
    const std::string status = s.Text(0);
    if (status != RunStatusName(RunStatus::kRunning)) {
      return Status::InvalidArgument(what + ": the run is " + status + ", not running");
    }
  }
  // A resent batch was acknowledged above even when full; a new one needs room.
  CDKF_RETURN_IF_ERROR(CheckRoomOnDisk(what));

  const int64_t n = static_cast<int64_t>(frames.size());
  {
    CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db, *cache_, Sql::kInsertBatch, what));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
    CDKF_RETURN_IF_ERROR(s.Bind(2, batch, what));
    CDKF_RETURN_IF_ERROR(s.Bind(3, n, what));
    CDKF_RETURN_IF_ERROR(s.Run(what + ": insert batch"));
  }
  if (input != nullptr) CDKF_RETURN_IF_ERROR(InsertInput(db, *cache_, run, batch, *input, what));

  // The rows: the error's context ("insert frame 0001/12") is built only on an error.
  auto failed = [&](int rc, const FrameRow& f) {
    return SqliteError(db, rc,
                       what + ": insert frame " + f.sequence + "/" + std::to_string(f.frame));
  };
  auto bind_frame = [&](Statement& s, int p, size_t i) {
    const FrameRow& f = frames[i];
    int rc = SQLITE_OK;
    for (int b : {s.BindRaw(p + 1, run), s.BindRaw(p + 2, batch), s.BindRaw(p + 3, f.sequence),
                  s.BindRaw(p + 4, static_cast<int64_t>(f.frame)),
                  s.BindRaw(p + 5, static_cast<int64_t>(f.detections)),
                  s.BindRaw(p + 6, static_cast<int64_t>(f.fused)),
                  s.BindRaw(p + 7, static_cast<int64_t>(f.tracks)), s.BindCountRaw(p + 8, f.tp),
                  s.BindCountRaw(p + 9, f.fp), s.BindCountRaw(p + 10, f.fn),
                  s.BindCountRaw(p + 11, f.ids), s.BindRaw(p + 12, f.processing_ms)})
      if (rc == SQLITE_OK) rc = b;
    return rc;
  };
  CDKF_RETURN_IF_ERROR(InsertRows(
      db, *cache_, StatementCache::kFrames, frames.size(), bind_frame,
      [&](int rc, size_t i) { return failed(rc, frames[i]); }, what));
  CDKF_RETURN_IF_ERROR(InsertTrackBlocks(db, *cache_, run, batch, blocks, what));

  {
    CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db, *cache_, Sql::kAddFrames, what));
    CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
    CDKF_RETURN_IF_ERROR(s.Bind(2, n, what));
    CDKF_RETURN_IF_ERROR(s.Run(what + ": update frame count"));
  }
  if (before_commit_) before_commit_(run, batch);
  CDKF_RETURN_IF_ERROR(tx.Commit(what));
  return CommitResult::kCommitted;
}

Status SqliteRunStore::ReopenRun(int64_t run) {
  const std::string what = "reopen " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(Transaction tx,
                        Transaction::Begin(db_.get(), what, gate_.get(), cache_.get()));
  CDKF_ASSIGN_OR_RETURN(Statement s,
                        Statement::Prepare(db_.get(),
                                           "UPDATE runs SET status = 'running', finished = NULL, "
                                           "evaluation_json = NULL WHERE id = ?1 "
                                           "AND status IN ('interrupted', 'failed')",
                                           what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(s.Run(what));
  if (sqlite3_changes(db_.get()) == 0) {
    return RefusedForItsStatus(*this, run, what,
                               "; only an interrupted or failed run can be resumed");
  }
  return tx.Commit(what);
}

void SqliteRunStore::SetBeforeCommitHookForTesting(std::function<void(int64_t, int64_t)> hook) {
  before_commit_ = std::move(hook);
}

Status SqliteRunStore::FinishRun(int64_t run, RunStatus status,
                                 const std::string& evaluation_json) {
  const std::string what = "finish " + RunName(run) + " as " + std::string(RunStatusName(status));
  if (status == RunStatus::kRunning) {
    return Status::InvalidArgument(what + ": a run cannot be finished as running");
  }
  CDKF_ASSIGN_OR_RETURN(Transaction tx,
                        Transaction::Begin(db_.get(), what, gate_.get(), cache_.get()));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(
          db_.get(),
          std::string("UPDATE runs SET status = ?2, evaluation_json = ?3, finished = ") + kNow +
              " WHERE id = ?1 AND status = 'running'",
          what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(s.Bind(2, std::string(RunStatusName(status)), what));
  CDKF_RETURN_IF_ERROR(s.Bind(3, evaluation_json, what));
  CDKF_RETURN_IF_ERROR(s.Run(what));
  if (sqlite3_changes(db_.get()) == 0)
    return RefusedForItsStatus(*this, run, what, ", not running");
  return tx.Commit(what);
}

}  // namespace cdkf::storage
