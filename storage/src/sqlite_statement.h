// The SQLite C API wrapped for the SQLite store (sqlite_run_store.h): errors as Status, two
// move-only RAII types, Statement (finalizes in its destructor) and Transaction (rolls back
// unless committed), and the cache of the commit path's statements. Every value enters SQL
// through a bound parameter. Internal to storage/.
#pragma once

#include <sqlite3.h>

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "cdkf/check.h"
#include "cdkf/status.h"
#include "cdkf/storage/writer_gate.h"

namespace cdkf::storage::internal {

// "<what>: <sqlite3_errmsg> (SQLite code <extended code>)", with a Status code chosen from the
// SQLite result code.
Status SqliteError(sqlite3* db, int rc, const std::string& what);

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
Status Exec(sqlite3* db, std::string_view sql, const std::string& what);

// Runs every statement of a script (a migration), one prepared statement at a time.
Status ExecScript(sqlite3* db, const char* sql, const std::string& what);

// The statements of the commit path, prepared once per connection, not again for every batch
// (benchmarks/README.md, "Storage: measurements behind the design"). Finalized before the
// connection closes (SqliteRunStore declares the cache after the connection).
struct StatementCache {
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
  // the rows of a batch split into powers of two, so that the per-statement work (cursor
  // opening, the statement journal, the FK counters) is paid per chunk, not per row
  // (benchmarks/README.md, "Storage: measurements behind the design").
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

// The cached statement `which` of `db` (prepared on first use).
Result<Statement> CachedStatement(sqlite3* db, StatementCache& cache, StatementCache::Sql which,
                                  const std::string& what);

// The cached INSERT of 2^log2 rows into `table` (prepared on first use); its parameters are
// numbered row after row, kParamsPerRow[table] each.
Result<Statement> CachedMultiInsert(sqlite3* db, StatementCache& cache,
                                    StatementCache::MultiTable table, int log2,
                                    const std::string& what);

// A write transaction (BEGIN IMMEDIATE, so a writer waits for the lock up front instead of
// failing to upgrade later), inside the store's WriterGate if it has one. Move-only; rolls back
// in the destructor unless Commit() succeeded.
class Transaction {
 public:
  // With `cache`, BEGIN, COMMIT and ROLLBACK are its statements, prepared once per connection.
  static Result<Transaction> Begin(sqlite3* db, const std::string& what, WriterGate* gate = nullptr,
                                   StatementCache* cache = nullptr) {
    if (gate != nullptr) gate->EnterWrite();
    Transaction tx(db, gate, cache);  // leaves the gate again on every return below
    CDKF_RETURN_IF_ERROR(tx.Run(StatementCache::kBegin, what + ": begin transaction"));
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
    if (open_) (void)Run(StatementCache::kRollback, "rollback");
    if (gate_ != nullptr) gate_->ExitWrite();
  }

  Status Commit(const std::string& what) {
    CDKF_CHECK(open_);
    Status s = Run(StatementCache::kCommit, what + ": commit");
    if (s.ok()) {
      open_ = false;
      if (gate_ != nullptr) std::exchange(gate_, nullptr)->ExitWrite();
    }  // else still open: the destructor rolls it back
    return s;
  }

 private:
  Transaction(sqlite3* db, WriterGate* gate, StatementCache* cache)
      : db_(db), gate_(gate), cache_(cache) {}
  Status Run(StatementCache::Sql which, const std::string& what) {
    if (cache_ == nullptr) return Exec(db_, StatementCache::kText[which], what);
    CDKF_ASSIGN_OR_RETURN(Statement s, CachedStatement(db_, *cache_, which, what));
    return s.Run(what);
  }
  sqlite3* db_;
  WriterGate* gate_;
  StatementCache* cache_;
  bool open_ = false;
};

}  // namespace cdkf::storage::internal
