// SqliteRunStore: see sqlite_run_store.h. SQLite's C API is wrapped here in two move-only RAII
// types, Statement (finalizes in its destructor) and Transaction (rolls back unless committed);
// every value enters SQL through a bound parameter.
#include "cdkf/storage/sqlite_run_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <map>
#include <utility>

#include "cdkf/check.h"
#include "cdkf/printable.h"
#include "cdkf/storage/track_codec.h"

namespace cdkf::storage {
namespace internal {

struct Migration {
  int version;       // the NNN of NNN_name.sql; the script sets user_version to it
  const char* name;  // the file name, for errors
  const char* sql;   // the whole script
};
// Generated from schema/sql/sqlite/*.sql by storage/CMakeLists.txt, ordered by version 1, 2, ...
const std::vector<Migration>& EmbeddedMigrations();

}  // namespace internal

namespace {

// "<what>: <sqlite3_errmsg> (SQLite code <extended code>)", with a Status code chosen from the
// SQLite result code.
Status SqliteError(sqlite3* db, int rc, const std::string& what) {
  const int ext = db != nullptr ? sqlite3_extended_errcode(db) : rc;
  std::string msg = what + ": " + (db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc)) +
                    " (SQLite code " + std::to_string(ext) + ")";
  switch (rc & 0xff) {
    case SQLITE_CONSTRAINT:
    case SQLITE_MISMATCH:
    case SQLITE_RANGE:
      return Status::InvalidArgument(std::move(msg));
    case SQLITE_NOTADB:
    case SQLITE_CORRUPT:
      return Status::Corruption(std::move(msg));
    default:
      return Status::IoError(std::move(msg));
  }
}

// A prepared statement. Move-only; finalized by the destructor.
class Statement {
 public:
  // Prepares the first statement of `sql`; `*tail` (if given) receives the rest of the text.
  static Result<Statement> Prepare(sqlite3* db, std::string_view sql, const std::string& what,
                                   const char** tail = nullptr) {
    sqlite3_stmt* stmt = nullptr;
    const int rc = sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &stmt, tail);
    if (rc != SQLITE_OK) {
      sqlite3_finalize(stmt);
      return SqliteError(db, rc, what + ": prepare");
    }
    return Statement(db, stmt, true);
  }
  // A statement kept prepared by its owner (RunStore's cache): not finalized, but reset and its
  // bindings cleared by the destructor, ready for the next use.
  static Statement Borrow(sqlite3* db, sqlite3_stmt* stmt) { return Statement(db, stmt, false); }

  Statement(Statement&& other) noexcept
      : db_(other.db_), stmt_(std::exchange(other.stmt_, nullptr)), owned_(other.owned_) {}
  Statement& operator=(Statement&& other) noexcept {
    if (this != &other) {
      Release();
      db_ = other.db_;
      stmt_ = std::exchange(other.stmt_, nullptr);
      owned_ = other.owned_;
    }
    return *this;
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement() { Release(); }

  // Null for text that held only comments or white space.
  bool empty() const { return stmt_ == nullptr; }

  // Bind helpers; index is 1-based. Errors here are programmer errors (wrong index), but they
  // are reported as a Status all the same.
  Status Bind(int i, int64_t v, const std::string& what) {
    return Check(sqlite3_bind_int64(stmt_, i, v), what);
  }
  Status Bind(int i, double v, const std::string& what) {
    return Check(sqlite3_bind_double(stmt_, i, v), what);
  }
  Status Bind(int i, const std::string& v, const std::string& what) {
    return Check(
        sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT), what);
  }
  Status BindBlob(int i, std::string_view v, const std::string& what) {
    return Check(
        sqlite3_bind_blob(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT), what);
  }
  Status BindNull(int i, const std::string& what) {
    return Check(sqlite3_bind_null(stmt_, i), what);
  }
  // -1 (no ground truth) is stored as NULL.
  Status BindCount(int i, int v, const std::string& what) {
    return v == -1 ? BindNull(i, what) : Bind(i, static_cast<int64_t>(v), what);
  }

  // For a hot loop: binds and steps that return SQLite's code, so that the caller builds an
  // error's context only when there is an error (SqliteError).
  int BindRaw(int i, int64_t v) { return sqlite3_bind_int64(stmt_, i, v); }
  int BindRaw(int i, double v) { return sqlite3_bind_double(stmt_, i, v); }
  // Binds the text without copying it: `v` must stay alive and unchanged until the statement is
  // stepped (and is not read after: a borrowed statement's bindings are cleared on release).
  int BindRaw(int i, const std::string& v) {
    return sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_STATIC);
  }
  int BindCountRaw(int i, int v) {
    return v == -1 ? sqlite3_bind_null(stmt_, i) : sqlite3_bind_int64(stmt_, i, v);
  }
  // Steps to the end, ignoring rows: SQLITE_DONE or an error code.
  int RunRaw() {
    int rc;
    while ((rc = sqlite3_step(stmt_)) == SQLITE_ROW) {
    }
    return rc;
  }

  // true: a row is available; false: done.
  Result<bool> Step(const std::string& what) {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return SqliteError(db_, rc, what);
  }
  // Steps a statement that returns no rows (rows are ignored) to its end.
  Status Run(const std::string& what) {
    for (;;) {
      CDKF_ASSIGN_OR_RETURN(bool row, Step(what));
      if (!row) return Status::Ok();
    }
  }
  // Makes the statement ready for new bindings.
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  // Makes it ready to run again, keeping its bindings: for a loop that binds every parameter
  // before each step.
  void ResetKeepBindings() { sqlite3_reset(stmt_); }

  int64_t Int64(int col) const { return sqlite3_column_int64(stmt_, col); }
  double Double(int col) const { return sqlite3_column_double(stmt_, col); }
  bool IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  int Count(int col) const { return IsNull(col) ? -1 : static_cast<int>(Int64(col)); }
  std::string Blob(int col) const {
    const void* p = sqlite3_column_blob(stmt_, col);
    if (p == nullptr) return "";
    return std::string(static_cast<const char*>(p),
                       static_cast<size_t>(sqlite3_column_bytes(stmt_, col)));
  }
  std::string Text(int col) const {
    const unsigned char* p = sqlite3_column_text(stmt_, col);
    if (p == nullptr) return "";
    return std::string(reinterpret_cast<const char*>(p),
                       static_cast<size_t>(sqlite3_column_bytes(stmt_, col)));
  }

 private:
  Statement(sqlite3* db, sqlite3_stmt* stmt, bool owned) : db_(db), stmt_(stmt), owned_(owned) {}
  Status Check(int rc, const std::string& what) {
    return rc == SQLITE_OK ? Status::Ok() : SqliteError(db_, rc, what + ": bind");
  }
  void Release() {
    if (stmt_ == nullptr) return;
    if (owned_) {
      sqlite3_finalize(stmt_);
    } else {
      sqlite3_reset(stmt_);
      sqlite3_clear_bindings(stmt_);
    }
    stmt_ = nullptr;
  }

  sqlite3* db_;
  sqlite3_stmt* stmt_;
  bool owned_ = true;
};

// Prepares and runs one constant statement that needs no parameters.
Status Exec(sqlite3* db, std::string_view sql, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(Statement stmt, Statement::Prepare(db, sql, what));
  return stmt.Run(what);
}

// Runs every statement of a script (a migration), one prepared statement at a time.
Status ExecScript(sqlite3* db, const char* sql, const std::string& what) {
  const char* rest = sql;
  while (rest != nullptr && *rest != '\0') {
    const char* tail = nullptr;
    CDKF_ASSIGN_OR_RETURN(Statement stmt, Statement::Prepare(db, rest, what, &tail));
    if (!stmt.empty()) CDKF_RETURN_IF_ERROR(stmt.Run(what));
    rest = tail;
  }
  return Status::Ok();
}

}  // namespace

// The statements of the commit path, prepared once per connection: preparing them again for
// every batch took 5 % of the server's CPU (perf, 8 clients). Finalized before the connection
// closes (SqliteRunStore declares the cache after the connection).
struct internal::StatementCache {
  enum Sql {
    kBatchLookup,
    kInsertBatch,
    kFindObject,
    kInsertObject,
    kInsertPart,
    kInsertInput,
    kInsertBlock,
    kAddFrames,
    kBegin,
    kCommit,
    kRollback,
    kCount
  };
  static constexpr const char* kText[kCount] = {
      "SELECT r.status, EXISTS (SELECT 1 FROM batches b WHERE b.run_id = r.id AND b.batch = ?2) "
      "FROM runs r WHERE r.id = ?1",
      "INSERT INTO batches (run_id, batch, frames, committed) VALUES (?1, ?2, ?3, "
      "strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))",
      "SELECT id FROM input_objects WHERE sha256 = ?1",
      "INSERT INTO input_objects (sha256, data) VALUES (?1, ?2)",
      "INSERT INTO batch_parts (run_id, batch, position, object_id) VALUES (?1, ?2, ?3, ?4)",
      "INSERT INTO batch_inputs (run_id, batch, manifest) VALUES (?1, ?2, ?3)",
      "INSERT INTO track_blocks (run_id, batch, sequence, first_frame, last_frame, tracks, data) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
      "UPDATE runs SET frames = frames + ?2 WHERE id = ?1",
      "BEGIN IMMEDIATE",
      "COMMIT",
      "ROLLBACK",
  };
  std::array<sqlite3_stmt*, kCount> stmts{};

  // The commit's rows go in multi-row INSERTs: one statement of 2^k rows (k = 0 .. kMaxLog2),
  // the rows of a batch split into powers of two. Per-statement work (cursor opening, the
  // statement journal, the FK counters) was a quarter of a commit's CPU with one row per
  // statement (a 100-track-row batch: 267 -> 198 us in a micro-benchmark with 32-row chunks).
  static constexpr int kMaxLog2 = 5;  // 32 rows, 384 parameters
  enum MultiTable { kFrames, kMultiTables };
  static constexpr int kParamsPerRow[kMultiTables] = {12};
  static constexpr const char* kMultiHead[kMultiTables] = {
      "INSERT INTO frames (run_id, batch, sequence, frame, detections, fused, tracks, tp, fp, "
      "fn, ids, processing_ms) VALUES "};
  std::array<std::array<sqlite3_stmt*, kMaxLog2 + 1>, kMultiTables> multi{};

  StatementCache() = default;
  StatementCache(const StatementCache&) = delete;
  StatementCache& operator=(const StatementCache&) = delete;
  ~StatementCache() {
    for (sqlite3_stmt* st : stmts) sqlite3_finalize(st);
    for (const auto& table : multi)
      for (sqlite3_stmt* st : table) sqlite3_finalize(st);
  }
};

namespace {

// Prepares `sql` into the cache slot `st` unless it holds a statement already, and borrows it
// (reset when the result goes out of scope). On an error the slot stays empty.
Result<Statement> BorrowCached(sqlite3* db, sqlite3_stmt*& st, const char* sql,
                               const std::string& what) {
  if (st == nullptr) {
    const int rc = sqlite3_prepare_v3(db, sql, -1, SQLITE_PREPARE_PERSISTENT, &st, nullptr);
    if (rc != SQLITE_OK) {
      sqlite3_finalize(st);
      st = nullptr;
      return SqliteError(db, rc, what);
    }
  }
  return Statement::Borrow(db, st);
}

// The cached statement `which` of `db` (prepared on first use).
Result<Statement> CachedStatement(sqlite3* db, internal::StatementCache& cache,
                                  internal::StatementCache::Sql which, const std::string& what) {
  return BorrowCached(db, cache.stmts[which], internal::StatementCache::kText[which],
                      what + ": prepare");
}

// The cached INSERT of 2^log2 rows into `table` (prepared on first use); its parameters are
// numbered row after row, kParamsPerRow[table] each.
Result<Statement> CachedMultiInsert(sqlite3* db, internal::StatementCache& cache,
                                    internal::StatementCache::MultiTable table, int log2,
                                    const std::string& what) {
  using C = internal::StatementCache;
  sqlite3_stmt*& st = cache.multi[table][static_cast<size_t>(log2)];
  if (st != nullptr) return Statement::Borrow(db, st);
  std::string sql = C::kMultiHead[table];
  std::string row = "(";
  for (int p = 0; p < C::kParamsPerRow[table]; ++p) row += p == 0 ? "?" : ", ?";
  row += ")";
  for (int r = 0; r < (1 << log2); ++r) sql += (r == 0 ? "" : ", ") + row;
  return BorrowCached(db, st, sql.c_str(),
                      what + ": prepare a " + std::to_string(1 << log2) + "-row insert");
}

// Inserts rows [0, n) of `table`: chunks of 32, 16, ... 1 rows, each one statement.
// bind(statement, first parameter - 1, row) binds a row and returns SQLite's code. A chunk that
// fails is undone by SQLite (the statement's changes only) and its rows are inserted one by one,
// so the error names its row: fail(code, row) builds it. When the failure ended the
// transaction as well (SQLite does so for some errors, e.g. a full disk), nothing is retried
// outside it: the chunk's first row is named.
template <typename Bind, typename Fail>
Status InsertRows(sqlite3* db, internal::StatementCache& cache,
                  internal::StatementCache::MultiTable table, size_t n, Bind bind, Fail fail,
                  const std::string& what) {
  using C = internal::StatementCache;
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

// A write transaction (BEGIN IMMEDIATE, so a writer waits for the lock up front instead of
// failing to upgrade later), inside the store's WriterGate if it has one. Move-only; rolls back
// in the destructor unless Commit() succeeded.
class Transaction {
 public:
  // With `cache`, BEGIN, COMMIT and ROLLBACK are its statements, prepared once per connection
  // (preparing them for every batch showed in the commit's profile).
  static Result<Transaction> Begin(sqlite3* db, const std::string& what, WriterGate* gate = nullptr,
                                   internal::StatementCache* cache = nullptr) {
    if (gate != nullptr) gate->EnterWrite();
    Transaction tx(db, gate, cache);  // leaves the gate again on every return below
    CDKF_RETURN_IF_ERROR(tx.Run(internal::StatementCache::kBegin, what + ": begin transaction"));
    tx.open_ = true;
    return tx;
  }
  Transaction(Transaction&& other) noexcept
      : db_(std::exchange(other.db_, nullptr)),
        gate_(std::exchange(other.gate_, nullptr)),
        cache_(std::exchange(other.cache_, nullptr)),
        open_(std::exchange(other.open_, false)) {}
  Transaction& operator=(Transaction&&) = delete;
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction() {
    // A failed ROLLBACK leaves nothing to do: SQLite rolls back on close as well.
    if (open_) (void)Run(internal::StatementCache::kRollback, "rollback");
    if (gate_ != nullptr) gate_->ExitWrite();
  }

  Status Commit(const std::string& what) {
    CDKF_CHECK(open_);
    Status s = Run(internal::StatementCache::kCommit, what + ": commit");
    if (s.ok()) {
      open_ = false;
      if (gate_ != nullptr) std::exchange(gate_, nullptr)->ExitWrite();
    }  // else still open: the destructor rolls it back
    return s;
  }

 private:
  Transaction(sqlite3* db, WriterGate* gate, internal::StatementCache* cache)
      : db_(db), gate_(gate), cache_(cache) {}
  Status Run(internal::StatementCache::Sql which, const std::string& what) {
    if (cache_ == nullptr) return Exec(db_, internal::StatementCache::kText[which], what);
    CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db_, *cache_, which, what));
    return s.Run(what);
  }
  sqlite3* db_;
  WriterGate* gate_;
  internal::StatementCache* cache_;
  bool open_ = false;
};

// Current UTC time in ISO-8601 with milliseconds, from SQLite's clock.
constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

// Inside a write transaction: a batch's input, its parts (each stored unless a batch of some run
// stored it already; batch_parts counts it) and its manifest.
Status InsertInput(sqlite3* db, internal::StatementCache& cache, int64_t run, int64_t batch,
                   const EncodedInput& input, const std::string& what) {
  using Sql = internal::StatementCache::Sql;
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

// Inside a write transaction: a batch's tracks, a block per sequence.
Status InsertTrackBlocks(sqlite3* db, internal::StatementCache& cache, int64_t run, int64_t batch,
                         const std::vector<TrackBlock>& blocks, const std::string& what) {
  for (const TrackBlock& b : blocks) {
    const std::string at = what + ": insert the tracks of sequence " + b.sequence;
    CDKF_ASSIGN_OR_RETURN(
        Statement s,
        CachedStatement(db, cache, internal::StatementCache::kInsertBlock, at));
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

// Migration 008's second half, in its transaction (its script renamed the old tables): every
// stored input into parts and a manifest, every track row into its batch's block, and the old
// tables dropped.
Status MoveLegacyInputsAndTracks(sqlite3* db, const std::string& what) {
  internal::StatementCache cache;
  {
    CDKF_ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db, "SELECT run_id, batch, input FROM legacy_batch_inputs ORDER BY run_id, batch",
            what));
    for (;;) {
      CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what + ": read the stored inputs"));
      if (!row) break;
      const int64_t run = s.Int64(0), batch = s.Int64(1);
      const std::string at =
          what + ": the input of batch " + std::to_string(batch) + " of run " + std::to_string(run);
      CDKF_RETURN_IF_ERROR(
          InsertInput(db, cache, run, batch, MigrateLegacyInput(s.Blob(2)), at));
    }
  }
  int64_t moved = 0;
  {
    CDKF_ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db,
            "SELECT t.run_id, f.batch, t.sequence, t.frame, t.track_id, t.x, t.y, t.z, t.l, t.w, "
            "t.h, t.yaw, t.score, coalesce(t.type, 2) FROM legacy_tracks t JOIN frames f ON "
            "f.run_id = t.run_id AND f.sequence = t.sequence AND f.frame = t.frame "
            "ORDER BY t.run_id, f.batch, t.sequence, t.frame, t.ordinal, t.track_id",
            what));
    std::vector<TrackRow> rows;
    int64_t run = 0, batch = 0;
    auto flush = [&]() -> Status {
      if (rows.empty()) return Status::Ok();
      std::vector<const TrackRow*> pointers;
      for (const TrackRow& t : rows) pointers.push_back(&t);
      const std::string at =
          what + ": the tracks of batch " + std::to_string(batch) + " of run " + std::to_string(run);
      CDKF_RETURN_IF_ERROR(
          InsertTrackBlocks(db, cache, run, batch, EncodeTrackBlocks(pointers), at));
      moved += static_cast<int64_t>(rows.size());
      rows.clear();
      return Status::Ok();
    };
    for (;;) {
      CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what + ": read the stored tracks"));
      if (!row) break;
      if (s.Int64(0) != run || s.Int64(1) != batch) {
        CDKF_RETURN_IF_ERROR(flush());
        run = s.Int64(0);
        batch = s.Int64(1);
      }
      TrackRow t;
      t.sequence = s.Text(2);
      t.frame = static_cast<int>(s.Int64(3));
      t.track_id = static_cast<int>(s.Int64(4));
      t.box = Box3D{s.Double(5), s.Double(6), s.Double(7), s.Double(8),
                    s.Double(9), s.Double(10), s.Double(11)};
      t.score = s.Double(12);
      t.type = static_cast<int>(s.Int64(13));
      rows.push_back(std::move(t));
    }
    CDKF_RETURN_IF_ERROR(flush());
  }
  {
    CDKF_ASSIGN_OR_RETURN(Statement s,
                          Statement::Prepare(db, "SELECT count(*) FROM legacy_tracks", what));
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what + ": count the stored tracks"));
    if (row && s.Int64(0) != moved) {
      return Status::Corruption(what + ": " + std::to_string(s.Int64(0) - moved) +
                                " stored tracks belong to no stored frame");
    }
  }
  return ExecScript(db, "DROP TABLE legacy_batch_inputs; DROP TABLE legacy_tracks;",
                    what + ": drop the old tables");
}

Result<int> UserVersion(sqlite3* db, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(Statement stmt, Statement::Prepare(db, "PRAGMA user_version", what));
  CDKF_ASSIGN_OR_RETURN(bool row, stmt.Step(what + ": read user_version"));
  if (!row) return Status::Internal(what + ": PRAGMA user_version returned no row");
  return static_cast<int>(stmt.Int64(0));
}

// Applies the migrations the file lacks, each in a transaction of its own. Runs them with
// PRAGMA foreign_keys off, as SQLite's procedure for changing a table asks (a migration that
// rebuilds a table drops the old one: with foreign keys on, the drop would delete every row
// that refers to it), and checks the foreign keys (PRAGMA foreign_key_check) before each
// commit instead. The pragma cannot change inside a transaction, so it is set here, between
// them, and set back to what it was on every return.
Status ApplyMigrationsWithoutForeignKeys(sqlite3* db, const std::string& what);

Status ApplyMigrations(sqlite3* db, const std::string& what) {
  bool foreign_keys = false;
  {
    CDKF_ASSIGN_OR_RETURN(Statement get, Statement::Prepare(db, "PRAGMA foreign_keys", what));
    CDKF_ASSIGN_OR_RETURN(bool row, get.Step(what + ": read foreign_keys"));
    foreign_keys = row && get.Int64(0) != 0;
  }
  CDKF_RETURN_IF_ERROR(Exec(db, "PRAGMA foreign_keys = OFF", what + ": set foreign_keys off"));
  const Status applied = ApplyMigrationsWithoutForeignKeys(db, what);
  const Status restored =
      foreign_keys ? Exec(db, "PRAGMA foreign_keys = ON", what + ": set foreign_keys back on")
                   : Status::Ok();
  return applied.ok() ? restored : applied;
}

Status ApplyMigrationsWithoutForeignKeys(sqlite3* db, const std::string& what) {
  for (const internal::Migration& m : internal::EmbeddedMigrations()) {
    const std::string step = what + ": migration " + m.name;
    CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(db, step));
    // Read inside the write transaction, so two processes opening a new file do not both
    // apply the same migration.
    CDKF_ASSIGN_OR_RETURN(int version, UserVersion(db, step));
    if (version >= m.version) continue;  // rolled back: nothing was written
    CDKF_RETURN_IF_ERROR(ExecScript(db, m.sql, step));
    if (m.version == 8) CDKF_RETURN_IF_ERROR(MoveLegacyInputsAndTracks(db, step));
    CDKF_ASSIGN_OR_RETURN(int after, UserVersion(db, step));
    if (after != m.version) {
      return Status::Internal(step + ": script set user_version to " + std::to_string(after) +
                              ", expected " + std::to_string(m.version));
    }
    {
      CDKF_ASSIGN_OR_RETURN(Statement check,
                            Statement::Prepare(db, "PRAGMA foreign_key_check", step));
      CDKF_ASSIGN_OR_RETURN(bool violation, check.Step(step + ": check the foreign keys"));
      if (violation) {
        return Status::Corruption(step + ": a row of table " + check.Text(0) + " (rowid " +
                                  check.Text(1) + ") refers to a missing row of table " +
                                  check.Text(2));
      }
    }
    CDKF_RETURN_IF_ERROR(tx.Commit(step));
  }
  return Status::Ok();
}

constexpr const char* kRunColumns =
    "id, name, preset, config_json, dataset, protocol, iou, software_version, status, created, "
    "finished, frames, owner, credential_sha256, client_version, source_commit, note, agents";

Result<RunRow> ReadRun(const Statement& s) {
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

// Reads the tags of the runs in `runs` (ordered by id) from `sql`, whose rows are (run_id, key,
// value) ordered by run_id; parameter 1, if any, is bound to `one_run`.
Status ReadTags(sqlite3* db, const char* sql, std::optional<int64_t> one_run,
                std::vector<RunRow>* runs, const std::string& what) {
  if (runs->empty()) return Status::Ok();
  CDKF_ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db, sql, what + ": tags"));
  if (one_run) CDKF_RETURN_IF_ERROR(s.Bind(1, *one_run, what));
  size_t at = 0;  // runs and tag rows are both ordered by run id: one merge pass
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what + ": tags"));
    if (!row) break;
    const int64_t id = s.Int64(0);
    while (at < runs->size() && (*runs)[at].id < id) ++at;
    if (at == runs->size()) break;
    if ((*runs)[at].id == id) (*runs)[at].info.tags[s.Text(1)] = s.Text(2);
  }
  return Status::Ok();
}

std::string RunName(int64_t run) { return "run " + std::to_string(run); }

// The largest value a --db read takes from a file [bytes]: far above any stored evaluation or
// batch input, far below what a crafted row could make a reader allocate.
constexpr int kMaxReadValueBytes = 256 << 20;

// The schema objects of a database (tables, indexes, views, triggers: what sqlite_schema lists),
// each "type name: sql".
Result<std::map<std::string, std::string>> SchemaObjects(sqlite3* db, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(
      Statement stmt,
      Statement::Prepare(db, "SELECT type, name, coalesce(sql, '') FROM sqlite_schema", what));
  std::map<std::string, std::string> objects;
  while (true) {
    CDKF_ASSIGN_OR_RETURN(bool row, stmt.Step(what + ": read the schema"));
    if (!row) break;
    objects[stmt.Text(0) + " '" + stmt.Text(1) + "'"] = stmt.Text(2);
  }
  return objects;
}

// InvalidArgument unless the schema of `db` is exactly what the migrations make: a file with a
// view, trigger or table of its own (a recursive view that never ends, a view of zeroblob(1e9))
// is not a CDKF-Track database, whatever its user_version says.
Status CheckSchemaIsOurs(sqlite3* db, const std::string& what) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(":memory:", &raw, SQLITE_OPEN_READWRITE, nullptr);
  struct Close {
    void operator()(sqlite3* d) const { sqlite3_close_v2(d); }
  };
  std::unique_ptr<sqlite3, Close> reference(raw);
  if (rc != SQLITE_OK) return SqliteError(reference.get(), rc, what + ": the reference schema");
  CDKF_RETURN_IF_ERROR(ApplyMigrations(reference.get(), what + ": the reference schema"));
  CDKF_ASSIGN_OR_RETURN(auto expected, SchemaObjects(reference.get(), what));
  CDKF_ASSIGN_OR_RETURN(auto got, SchemaObjects(db, what));
  const auto refuse = [&](const std::string& why) {
    return Status::InvalidArgument(what + ": not a CDKF-Track database of schema version " +
                                   std::to_string(SqliteRunStore::KnownSchemaVersion()) + ": " +
                                   why);
  };
  for (const auto& [object, sql] : got) {
    const auto it = expected.find(object);
    if (it == expected.end()) {
      return refuse(EscapedText(object, 256) + " is not part of the schema");
    }
    if (it->second != sql) {
      return refuse(EscapedText(object, 256) + " is not as the migrations made it");
    }
  }
  for (const auto& [object, sql] : expected) {
    if (!got.count(object)) return refuse(object + " is missing");
  }
  return Status::Ok();
}

}  // namespace

void SqliteRunStore::Closer::operator()(sqlite3* db) const { sqlite3_close_v2(db); }

SqliteRunStore::SqliteRunStore(std::unique_ptr<sqlite3, Closer> db,
                               std::shared_ptr<WriterGate> gate, int64_t max_size_bytes,
                               std::optional<DatabaseLock> lock)
    : db_(std::move(db)),
      cache_(std::make_unique<internal::StatementCache>()),
      gate_(std::move(gate)),
      max_size_bytes_(max_size_bytes),
      lock_(std::move(lock)) {}

Status SqliteRunStore::CheckRoomOnDisk(const std::string& what) const {
  if (max_size_bytes_ <= 0) return Status::Ok();
  const char* file = sqlite3_db_filename(db_.get(), "main");
  if (file == nullptr || *file == '\0') return Status::Ok();  // an in-memory database
  std::error_code ec;
  const auto size_of = [&](const std::string& p) -> int64_t {
    const auto n = std::filesystem::file_size(p, ec);
    return ec ? 0 : static_cast<int64_t>(n);  // no WAL yet: 0
  };
  const int64_t db_bytes = size_of(file), wal_bytes = size_of(std::string(file) + "-wal");
  if (db_bytes + wal_bytes < max_size_bytes_) return Status::Ok();
  return Status::IoError(what + ": database or disk is full: the database file (" +
                         std::to_string(db_bytes) + " bytes) and its write-ahead log (" +
                         std::to_string(wal_bytes) + " bytes) have reached the limit of " +
                         std::to_string(max_size_bytes_) + " bytes");
}
SqliteRunStore::SqliteRunStore(SqliteRunStore&&) noexcept = default;
SqliteRunStore& SqliteRunStore::operator=(SqliteRunStore&&) noexcept = default;
SqliteRunStore::~SqliteRunStore() = default;

int SqliteRunStore::KnownSchemaVersion() {
  const auto& m = internal::EmbeddedMigrations();
  return m.empty() ? 0 : m.back().version;
}

Result<SqliteRunStore> SqliteRunStore::Open(const std::string& path, const OpenOptions& options) {
  const std::string what = "open " + path;
  if (options.max_size_bytes < 0) {
    return Status::InvalidArgument(what + ": max_size_bytes must not be negative");
  }
  // Before the file is even opened: a second server changes nothing.
  std::optional<DatabaseLock> lock;
  if (options.exclusive) {
    CDKF_ASSIGN_OR_RETURN(DatabaseLock taken, DatabaseLock::Acquire(path));
    lock.emplace(std::move(taken));
  }
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(
      path.c_str(), &raw,
      options.read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
      nullptr);
  std::unique_ptr<sqlite3, Closer> db(raw);  // closes on every return below
  if (rc != SQLITE_OK) return SqliteError(db.get(), rc, what);
  sqlite3_extended_result_codes(db.get(), 1);
  sqlite3_busy_timeout(db.get(), kBusyTimeoutMs);
  if (options.read_only) {
    // A reader under a second name (a hard link) would not see the server's write-ahead log.
    CDKF_RETURN_IF_ERROR(ResolveDatabaseFile(path).status());
    // The first statement reads the header: a file that is not a database fails here.
    CDKF_ASSIGN_OR_RETURN(int version, UserVersion(db.get(), what));
    if (version != KnownSchemaVersion()) {
      return Status::InvalidArgument(
          what + ": schema version (user_version) " + std::to_string(version) + ", this build " +
          "reads version " + std::to_string(KnownSchemaVersion()) +
          (version < KnownSchemaVersion()
               ? " (a cdkf-server of this version migrates the file when it opens it: on a copy, "
                 "if the original must stay as it is)"
               : " (the file is of a newer CDKF-Track)"));
    }
    CDKF_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA query_only = ON", what + ": set query_only"));
    // A file from elsewhere: only the project's schema, no function of a schema object the
    // file brings, and no value larger than a stored evaluation can be.
    sqlite3_db_config(db.get(), SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, nullptr);
    sqlite3_db_config(db.get(), SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
    sqlite3_limit(db.get(), SQLITE_LIMIT_LENGTH, kMaxReadValueBytes);
    CDKF_RETURN_IF_ERROR(CheckSchemaIsOurs(db.get(), what));
    return SqliteRunStore(std::move(db), nullptr, 0, std::nullopt);
  }
  // SQLite silently opens a write-protected file read-only; the store must write, so say so.
  if (sqlite3_db_readonly(db.get(), "main") == 1) {
    return Status::IoError(what +
                           ": the database file is read-only (its permissions or its file "
                           "system do not allow writing); the run store needs to write it");
  }

  // The first statement reads the header: a file that is not a database fails here.
  {
    const std::string step = what + ": set journal_mode=WAL";
    CDKF_ASSIGN_OR_RETURN(Statement wal,
                          Statement::Prepare(db.get(), "PRAGMA journal_mode = WAL", step));
    CDKF_ASSIGN_OR_RETURN(bool row, wal.Step(step));
    const std::string mode = row ? wal.Text(0) : "";
    if (mode != "wal" && mode != "memory") {
      return Status::IoError(what + ": could not enable WAL (journal_mode is \"" + mode + "\")");
    }
  }
  CDKF_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA synchronous = NORMAL", what + ": set synchronous"));
  CDKF_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA foreign_keys = ON", what + ": set foreign_keys"));
  if (!options.auto_checkpoint) {
    CDKF_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA wal_autocheckpoint = 0",
                              what + ": turn off the automatic checkpoint"));
  }
  // A WAL that grew (a checkpoint fell behind) is truncated back to 64 MiB when it restarts, or to
  // a quarter of the size limit.
  const int64_t wal_limit =
      options.max_size_bytes > 0 ? std::min<int64_t>(67108864, options.max_size_bytes / 4)
                                 : 67108864;
  CDKF_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA journal_size_limit = " + std::to_string(wal_limit),
                            what + ": set journal_size_limit"));
  if (options.max_size_bytes > 0) {
    CDKF_ASSIGN_OR_RETURN(Statement ps, Statement::Prepare(db.get(), "PRAGMA page_size", what));
    CDKF_ASSIGN_OR_RETURN(bool row, ps.Step(what + ": read page_size"));
    const int64_t page = row ? ps.Int64(0) : 4096;
    const int64_t pages = std::max<int64_t>(1, options.max_size_bytes / std::max<int64_t>(1, page));
    // A pragma takes no bound parameters; the value is an integer computed here.
    CDKF_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA max_page_count = " + std::to_string(pages),
                              what + ": set max_page_count"));
  }

  CDKF_ASSIGN_OR_RETURN(int version, UserVersion(db.get(), what));
  if (version > KnownSchemaVersion()) {
    return Status::InvalidArgument(
        what + ": schema version (user_version) " + std::to_string(version) + " is newer than " +
        std::to_string(KnownSchemaVersion()) + ", the newest this build knows");
  }
  CDKF_RETURN_IF_ERROR(ApplyMigrations(db.get(), what));

  {
    const std::string step = what + ": mark runs left running as interrupted";
    CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(db.get(), step));
    CDKF_RETURN_IF_ERROR(
        Exec(db.get(), "UPDATE runs SET status = 'interrupted' WHERE status = 'running'", step));
    CDKF_RETURN_IF_ERROR(tx.Commit(step));
  }
  return SqliteRunStore(std::move(db), options.writer_gate, options.max_size_bytes,
                        std::move(lock));
}

Status SqliteRunStore::CheckRunExists(int64_t run, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(Statement s,
                        Statement::Prepare(db_.get(), "SELECT 1 FROM runs WHERE id = ?1", what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
  if (!row) return Status::NotFound(what + ": no run with id " + std::to_string(run));
  return Status::Ok();
}

Result<int64_t> SqliteRunStore::BeginRun(const RunInfo& info) {
  const std::string what = "begin run \"" + info.name + "\"";
  CDKF_RETURN_IF_ERROR(CheckFinite(info.iou, "iou", what));
  CDKF_RETURN_IF_ERROR(ValidateRunMetadata(info, what));
  CDKF_RETURN_IF_ERROR(CheckRoomOnDisk(what));
  CDKF_ASSIGN_OR_RETURN(Transaction tx,
                        Transaction::Begin(db_.get(), what, gate_.get(), cache_.get()));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(
          db_.get(),
          std::string("INSERT INTO runs (name, preset, config_json, dataset, protocol, iou, "
                      "software_version, owner, credential_sha256, client_version, "
                      "source_commit, note, agents, status, created) VALUES (?1, ?2, ?3, ?4, ?5, "
                      "?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, 'running', ") +
              kNow + ")",
          what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, info.name, what));
  CDKF_RETURN_IF_ERROR(s.Bind(2, info.preset, what));
  CDKF_RETURN_IF_ERROR(s.Bind(3, info.config_json, what));
  CDKF_RETURN_IF_ERROR(s.Bind(4, info.dataset, what));
  CDKF_RETURN_IF_ERROR(s.Bind(5, info.protocol, what));
  CDKF_RETURN_IF_ERROR(s.Bind(6, info.iou, what));
  CDKF_RETURN_IF_ERROR(s.Bind(7, info.software_version, what));
  CDKF_RETURN_IF_ERROR(s.Bind(8, info.owner, what));
  CDKF_RETURN_IF_ERROR(s.Bind(9, info.credential_sha256, what));
  CDKF_RETURN_IF_ERROR(s.Bind(10, info.client_version, what));
  CDKF_RETURN_IF_ERROR(s.Bind(11, info.source_commit, what));
  CDKF_RETURN_IF_ERROR(s.Bind(12, info.note, what));
  CDKF_RETURN_IF_ERROR(s.Bind(13, info.agents_json, what));
  CDKF_RETURN_IF_ERROR(s.Run(what));
  const auto id = static_cast<int64_t>(sqlite3_last_insert_rowid(db_.get()));
  RunMetadataChange tags;
  tags.set_tags = info.tags;
  CDKF_RETURN_IF_ERROR(WriteMetadata(id, tags, what));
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
        Statement s, Statement::Prepare(
                         db_.get(), "DELETE FROM run_tags WHERE run_id = ?1 AND key = ?2", what));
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
  CDKF_ASSIGN_OR_RETURN(Statement count,
                        Statement::Prepare(db_.get(),
                                           "SELECT count(*) FROM run_tags WHERE run_id = ?1", what));
  CDKF_RETURN_IF_ERROR(count.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(bool row, count.Step(what));
  if (row && count.Int64(0) > static_cast<int64_t>(kMaxTagsPerRun)) {
    return Status::InvalidArgument(what + ": the run would have " +
                                   std::to_string(count.Int64(0)) + " tags, more than " +
                                   std::to_string(kMaxTagsPerRun));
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
    return SqliteError(db, rc, what + ": insert frame " + f.sequence + "/" + std::to_string(f.frame));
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
      db, *cache_, internal::StatementCache::kFrames, frames.size(), bind_frame,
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
    Result<RunRow> row = GetRun(run);
    if (!row.ok()) return row.status().WithPrefix(what);
    return Status::InvalidArgument(what + ": the run is " +
                                   std::string(RunStatusName(row->status)) +
                                   "; only an interrupted or failed run can be resumed");
  }
  return tx.Commit(what);
}

Result<std::string> SqliteRunStore::IntegrityCheck() {
  const std::string what = "integrity check";
  CDKF_ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_.get(), "PRAGMA integrity_check", what));
  std::string out;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
    if (!out.empty()) out += "; ";
    out += s.Text(0);
  }
  return out;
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
  if (sqlite3_changes(db_.get()) == 0) {
    Result<RunRow> row = GetRun(run);
    if (!row.ok()) return row.status().WithPrefix(what);
    return Status::InvalidArgument(what + ": the run is " +
                                   std::string(RunStatusName(row->status)) + ", not running");
  }
  return tx.Commit(what);
}

namespace {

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

Result<std::vector<RunRow>> SqliteRunStore::ListRuns(const RunFilter& filter) {
  const std::string what = "list runs";
  if (filter.limit < 0 || filter.offset < 0) {
    return Status::InvalidArgument(what + ": limit and offset must not be negative");
  }
  const int page = 8 + 2 * static_cast<int>(filter.tags.size());
  const std::string sql = std::string("SELECT ") + kRunColumns + " FROM runs" +
                          RunFilterWhere(filter) + " ORDER BY id" +
                          (filter.descending ? " DESC" : "") + " LIMIT ?" +
                          std::to_string(page) + " OFFSET ?" + std::to_string(page + 1);
  CDKF_ASSIGN_OR_RETURN(Statement s, Statement::Prepare(db_.get(), sql, what));
  CDKF_ASSIGN_OR_RETURN(const int next, BindRunFilter(s, filter, what));
  CDKF_RETURN_IF_ERROR(s.Bind(next, filter.limit == 0 ? int64_t{-1} : filter.limit, what));
  CDKF_RETURN_IF_ERROR(s.Bind(next + 1, filter.offset, what));
  std::vector<RunRow> runs;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
    Result<RunRow> r = ReadRun(s);
    if (!r.ok()) return r.status().WithPrefix(what);
    runs.push_back(std::move(r).value());
  }
  if (runs.empty()) return runs;
  // The tags of the page's ids only (a page of 5 of 300,000 runs read every tag before).
  std::vector<RunRow*> by_id;
  for (RunRow& r : runs) by_id.push_back(&r);
  std::sort(by_id.begin(), by_id.end(), [](const RunRow* a, const RunRow* b) { return a->id < b->id; });
  CDKF_ASSIGN_OR_RETURN(
      Statement t,
      Statement::Prepare(db_.get(),
                         "SELECT run_id, key, value FROM run_tags WHERE run_id BETWEEN ?1 AND ?2 "
                         "ORDER BY run_id, key",
                         what + ": tags"));
  CDKF_RETURN_IF_ERROR(t.Bind(1, by_id.front()->id, what));
  CDKF_RETURN_IF_ERROR(t.Bind(2, by_id.back()->id, what));
  size_t at = 0;  // runs and tag rows both by run id: one merge pass
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, t.Step(what + ": tags"));
    if (!row) break;
    const int64_t id = t.Int64(0);
    while (at < by_id.size() && by_id[at]->id < id) ++at;
    if (at == by_id.size()) break;
    if (by_id[at]->id == id) by_id[at]->info.tags[t.Text(1)] = t.Text(2);
  }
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
      Statement::Prepare(db_.get(),
                         std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = ?1", what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
  if (!row) return Status::NotFound(what + ": no run with id " + std::to_string(run));
  Result<RunRow> r = ReadRun(s);
  if (!r.ok()) return r.status().WithPrefix(what);
  std::vector<RunRow> one{std::move(r).value()};
  CDKF_RETURN_IF_ERROR(ReadTags(db_.get(),
                                "SELECT run_id, key, value FROM run_tags WHERE run_id = ?1 "
                                "ORDER BY key",
                                run, &one, what));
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

Result<CheckpointResult> SqliteRunStore::Checkpoint(bool restart) {
  CheckpointResult r;
  const int rc = sqlite3_wal_checkpoint_v2(
      db_.get(), nullptr, restart ? SQLITE_CHECKPOINT_RESTART : SQLITE_CHECKPOINT_PASSIVE,
      &r.wal_frames, &r.checkpointed_frames);
  if (rc != SQLITE_OK && rc != SQLITE_BUSY) return SqliteError(db_.get(), rc, "checkpoint");
  r.busy = rc == SQLITE_BUSY;
  return r;
}

Result<std::vector<FrameRow>> SqliteRunStore::GetFrames(int64_t run, const std::string& sequence) {
  const std::string what = "get frames of " + RunName(run) + " sequence " + sequence;
  CDKF_RETURN_IF_ERROR(CheckRunExists(run, what));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(
          db_.get(),
          "SELECT frame, detections, fused, tracks, tp, fp, fn, ids, processing_ms FROM frames "
          "WHERE run_id = ?1 AND sequence = ?2 ORDER BY frame",
          what));
  CDKF_RETURN_IF_ERROR(s.Bind(1, run, what));
  CDKF_RETURN_IF_ERROR(s.Bind(2, sequence, what));
  std::vector<FrameRow> frames;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(bool row, s.Step(what));
    if (!row) break;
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
    frames.push_back(std::move(f));
  }
  return frames;
}

Result<std::vector<std::string>> SqliteRunStore::GetSequences(int64_t run) {
  const std::string what = "get the sequences of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(run, what));
  CDKF_ASSIGN_OR_RETURN(
      Statement s,
      Statement::Prepare(
          db_.get(), "SELECT DISTINCT sequence FROM frames WHERE run_id = ?1 ORDER BY sequence",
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

}  // namespace cdkf::storage
