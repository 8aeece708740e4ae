// SqliteRunStore: the SQLite implementation of the storage port (run_store.h), the service's
// default: one embedded database file (schema/sql/sqlite/*.sql, described field by field in
// schema/README.md).
//
// A SqliteRunStore owns one sqlite3 connection and is move-only. Open() creates the file if
// needed, applies the compiled-in migrations by PRAGMA user_version (each in its own
// transaction), and sets WAL, synchronous=NORMAL, foreign_keys=ON and a busy timeout on the
// connection. It then marks every run still in status "running" as "interrupted": Open assumes
// that it is the only writer, so a run left running can only belong to a process that died.
//
// Errors carry sqlite3_errmsg ("commit batch 3 of run 7: insert frame 0001/12: UNIQUE
// constraint failed: ..."); Corruption for a file that is not a database.
//
// Thread safety: thread-compatible; use one from one thread at a time. Several connections
// (processes) may read one file concurrently thanks to WAL; writers wait up to kBusyTimeoutMs
// for each other.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/storage/database_lock.h"
#include "cdkf/storage/run_store.h"
#include "cdkf/storage/writer_gate.h"

struct sqlite3;

namespace cdkf::storage {

namespace internal {
struct StatementCache;  // sqlite_statement.h: the commit path's statements, prepared once
}  // namespace internal

struct OpenOptions {
  // Largest size the database may take on disk, in bytes: its file and its write-ahead log
  // together; 0 = no limit. The file alone is held to it by PRAGMA max_page_count (rounded down
  // to whole pages), and a run or batch is not begun while file and WAL together have reached it
  // (the WAL can grow while checkpoints are held up by readers), so the two can pass it by at most
  // the batch in progress. The WAL is also truncated to a quarter of it (at most 64 MiB) when it
  // restarts. Such a write fails like a full disk ("database or disk is full") and changes
  // nothing; marking a run failed still works.
  int64_t max_size_bytes = 0;
  // SQLite's automatic WAL checkpoint (at 1,000 pages) runs inside the commit that crosses it
  // and makes that commit take 10-100 ms. A server turns it off and calls Checkpoint() from a
  // second connection on a background thread instead.
  bool auto_checkpoint = true;
  // Shared with a BackgroundCheckpointer of the same file so that its WAL restarts get a turn
  // between this connection's write transactions (writer_gate.h); null = none.
  std::shared_ptr<WriterGate> writer_gate;
  // A server's open: take the database's DatabaseLock first and hold it as long as the store
  // lives, so that a second server refuses to start, before it marks any run interrupted.
  bool exclusive = false;
  // A reader's open (cdkf runs --db FILE): the file must exist and have this build's schema
  // version; nothing is written to it (no migration, no run marked interrupted, no pragma that
  // writes), and every method that writes fails with SQLite's "attempt to write a readonly
  // database". Readers may open a database a server is writing (WAL).
  bool read_only = false;
};

// What a checkpoint did: frames in the WAL, and how many of them are now in the database.
struct CheckpointResult {
  int wal_frames = 0;
  int checkpointed_frames = 0;
  bool busy = false;  // another connection held a lock it needed: done only in part, or not at all
};

class SqliteRunStore final : public RunStore {
 public:
  static constexpr int kBusyTimeoutMs = 5000;

  // The schema version this build knows (the number of schema/sql/sqlite/NNN_*.sql files).
  static int KnownSchemaVersion();

  // Opens or creates the database at `path`; see the file comment. A file whose user_version
  // is newer than KnownSchemaVersion() is refused with an error naming both versions; a file
  // that is not a database gives an error naming the path; a file (or file system) that is
  // read-only gives an IoError that says so.
  static Result<SqliteRunStore> Open(const std::string& path, const OpenOptions& options = {});

  SqliteRunStore(SqliteRunStore&&) noexcept;
  SqliteRunStore& operator=(SqliteRunStore&&) noexcept;
  SqliteRunStore(const SqliteRunStore&) = delete;
  SqliteRunStore& operator=(const SqliteRunStore&) = delete;
  ~SqliteRunStore() override;

  // The port (run_store.h). CommitBatch stores `input` as its parts (input_objects, counted by
  // batch_parts) and its manifest (batch_inputs), and the tracks as blocks (track_blocks):
  // schema/sql/sqlite/008_inputs_stored_once.sql.
  Result<int64_t> BeginRun(const RunInfo& info) override;
  using RunStore::CommitBatch;
  Result<CommitResult> CommitBatch(int64_t run, int64_t batch, const std::vector<FrameRow>& frames,
                                   const EncodedInput* input) override;
  Result<std::vector<StoredBatch>> GetBatches(int64_t run) override;
  Status ReopenRun(int64_t run) override;
  Status FinishRun(int64_t run, RunStatus status, const std::string& evaluation_json) override;
  using RunStore::ListRuns;
  Result<std::vector<RunRow>> ListRuns(const RunFilter& filter) override;
  Result<int64_t> CountRuns(const RunFilter& filter) override;
  Status UpdateRun(int64_t run, const RunMetadataChange& change) override;
  Status DeleteRun(int64_t run) override;
  Result<RunRow> GetRun(int64_t run) override;
  Result<std::string> GetEvaluation(int64_t run) override;
  using RunStore::GetTracks;
  Result<std::vector<TrackRow>> GetTracks(int64_t run, const std::string& sequence,
                                          std::optional<int> frame) override;
  Result<std::vector<FrameRow>> GetFrames(int64_t run, const std::string& sequence) override;
  Result<std::vector<std::string>> GetSequences(int64_t run) override;
  Result<InputStats> GetInputStats() override;

  // PRAGMA integrity_check: "ok", or SQLite's list of problems joined by "; ".
  Result<std::string> IntegrityCheck();

  // Fault injection for crash tests: called inside CommitBatch's transaction after every row is
  // written and just before COMMIT. Null (the default) = nothing.
  void SetBeforeCommitHookForTesting(std::function<void(int64_t run, int64_t batch)> hook);

  // A WAL checkpoint. Passive: copies the committed frames of the write-ahead log into the
  // database without blocking writers. A passive checkpoint never lets the WAL restart while a
  // writer commits back to back (the writer keeps appending to it), so `restart` waits for the
  // writer's current transaction, copies the rest and makes the next writer start the WAL from
  // its beginning (a stall of the writer about as long as one commit). Against a writer of the
  // same process, hold its WriterGate around a restart: SQLite's busy handler alone lets such a
  // writer keep the lock until it stops (writer_gate.h).
  Result<CheckpointResult> Checkpoint(bool restart = false);

 private:
  struct Closer {
    void operator()(sqlite3* db) const;
  };
  SqliteRunStore(std::unique_ptr<sqlite3, Closer> db, std::shared_ptr<WriterGate> gate,
                 int64_t max_size_bytes, std::optional<DatabaseLock> lock);

  // NotFound naming the id if `run` does not exist; `what` prefixes errors.
  Status CheckRunExists(int64_t run, const std::string& what);
  // IoError "<what>: database or disk is full: ..." once the file and its WAL together have
  // reached max_size_bytes_; OK without a limit.
  Status CheckRoomOnDisk(const std::string& what) const;
  // Inside a write transaction: applies `change` (tags, note) to `run`, and checks the tag count.
  Status WriteMetadata(int64_t run, const RunMetadataChange& change, const std::string& what);

  std::unique_ptr<sqlite3, Closer> db_;
  std::unique_ptr<internal::StatementCache> cache_;  // finalized before db_ closes
  std::shared_ptr<WriterGate> gate_;                 // null = none
  int64_t max_size_bytes_ = 0;                       // 0 = no limit
  std::optional<DatabaseLock> lock_;                 // OpenOptions::exclusive
  std::function<void(int64_t, int64_t)> before_commit_;
};

}  // namespace cdkf::storage
