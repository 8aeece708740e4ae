// The SQLite C API wrapped for the SQLite store: see sqlite_statement.h.
#include "sqlite_statement.h"

namespace cdkf::storage::internal {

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

Status Exec(sqlite3* db, std::string_view sql, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(Statement stmt, Statement::Prepare(db, sql, what));
  return stmt.Run(what);
}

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

}  // namespace

Result<Statement> CachedStatement(sqlite3* db, StatementCache& cache, StatementCache::Sql which,
                                  const std::string& what) {
  return BorrowCached(db, cache.stmts[which], StatementCache::kText[which], what + ": prepare");
}

Result<Statement> CachedMultiInsert(sqlite3* db, StatementCache& cache,
                                    StatementCache::MultiTable table, int log2,
                                    const std::string& what) {
  using C = StatementCache;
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

}  // namespace cdkf::storage::internal
