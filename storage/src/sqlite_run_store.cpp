// SqliteRunStore: see sqlite_run_store.h. The connection: its opening (pragmas, migrations, a
// reader's checks), its size limit and its maintenance (integrity check, WAL checkpoint). The
// writes are in sqlite_writes.cpp, the queries in sqlite_queries.cpp, the migrations in
// sqlite_schema.cpp and the wrapped C API in sqlite_statement.h.
#include "cdkf/storage/sqlite_run_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <utility>

#include "sqlite_schema.h"
#include "sqlite_statement.h"

namespace cdkf::storage {

namespace {

using internal::Exec;
using internal::SqliteError;
using internal::Statement;
using internal::Transaction;
using internal::UserVersion;

// The largest value a --db read takes from a file [bytes]: far above any stored evaluation or
// batch input, far below what a crafted row could make a reader allocate.
constexpr int kMaxReadValueBytes = 256 << 20;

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

int SqliteRunStore::KnownSchemaVersion() { return internal::KnownSqliteSchemaVersion(); }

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
    CDKF_RETURN_IF_ERROR(internal::CheckSchemaIsOurs(db.get(), what));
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
  const int64_t wal_limit = options.max_size_bytes > 0
                                ? std::min<int64_t>(67108864, options.max_size_bytes / 4)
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
  CDKF_RETURN_IF_ERROR(internal::ApplyMigrations(db.get(), what));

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

Result<CheckpointResult> SqliteRunStore::Checkpoint(bool restart) {
  CheckpointResult r;
  const int rc = sqlite3_wal_checkpoint_v2(
      db_.get(), nullptr, restart ? SQLITE_CHECKPOINT_RESTART : SQLITE_CHECKPOINT_PASSIVE,
      &r.wal_frames, &r.checkpointed_frames);
  if (rc != SQLITE_OK && rc != SQLITE_BUSY) return SqliteError(db_.get(), rc, "checkpoint");
  r.busy = rc == SQLITE_BUSY;
  return r;
}

}  // namespace cdkf::storage
