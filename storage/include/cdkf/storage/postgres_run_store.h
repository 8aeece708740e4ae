// PostgresRunStore: the run store on PostgreSQL (libpq), for a lab that keeps its runs in the
// database it already runs. The same contract as every store (run_store.h), the same tables as
// SQLite's schema in PostgreSQL's types, with migrations of its own (schema/sql/postgresql/,
// compiled in; applied in one transaction under an advisory lock, so servers that start together
// migrate once).
//
// One server per database, as with SQLite: an exclusive open takes a session-level advisory lock
// that PostgreSQL releases when the connection ends (a killed server included), and names the
// holder (its application_name, "cdkf-server <host> pid <pid>") when another has it; only under
// that lock are runs left running marked interrupted. Options::shared instead lets several
// servers share the database, each run held by one of them under a lease.
//
// Values round-trip exactly: doubles are sent with 17 significant digits and PostgreSQL 12+ prints
// the shortest exact text. A batch is committed in one round trip: the server-side function
// cdkf_commit_batch (schema/sql/postgresql/002_commit_function.sql), its rows as arrays.
//
// Thread-compatible (one caller at a time), like every RunStore. Move-only.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "cdkf/storage/run_store.h"

struct pg_conn;

namespace cdkf::storage {

class PostgresRunStore final : public RunStore {
 public:
  struct Options {
    bool exclusive = false;  // a server's open: the database's server lock, then mark interrupted
    // Several servers on the database (cdkf-server --shared): no server lock; every run a
    // server begins or resumes is held by `server_id` until a lease it renews (RenewLeases), a
    // commit from another server is refused, and a run whose lease ran out may be resumed (claimed)
    // by any server. Only runs with an expired lease are marked interrupted at open.
    bool shared = false;
    std::string server_id;           // unique among the servers (shared only)
    std::chrono::seconds lease{10};  // how long a run stays held without a renewal
  };

  // `conninfo` is a libpq connection string or URI ("postgresql://127.0.0.1:5432/cdkf").
  // IoError with libpq's message (the password, if any, not repeated) when it cannot connect;
  // InvalidArgument when the database's schema is newer than this build knows; IoError naming
  // the holder when `exclusive` and another server holds the database.
  static Result<PostgresRunStore> Open(const std::string& conninfo, const Options& options);
  static Result<PostgresRunStore> Open(const std::string& conninfo) { return Open(conninfo, {}); }
  static int KnownSchemaVersion();

  PostgresRunStore(PostgresRunStore&&) noexcept;
  PostgresRunStore& operator=(PostgresRunStore&&) noexcept;
  ~PostgresRunStore() override;

  Result<int64_t> BeginRun(const RunInfo& info) override;
  Result<CommitResult> CommitBatch(int64_t run, int64_t batch, const std::vector<FrameRow>& frames,
                                   const EncodedInput* input) override;
  using RunStore::CommitBatch;
  Result<std::vector<StoredBatch>> GetBatches(int64_t run) override;
  Status ReopenRun(int64_t run) override;
  Status FinishRun(int64_t run, RunStatus status, const std::string& evaluation_json) override;
  Result<std::vector<RunRow>> ListRuns(const RunFilter& filter) override;
  Result<int64_t> CountRuns(const RunFilter& filter) override;
  using RunStore::ListRuns;
  Status UpdateRun(int64_t run, const RunMetadataChange& change) override;
  Status DeleteRun(int64_t run) override;
  Result<RunRow> GetRun(int64_t run) override;
  Result<std::string> GetEvaluation(int64_t run) override;
  Result<std::vector<TrackRow>> GetTracks(int64_t run, const std::string& sequence,
                                          std::optional<int> frame) override;
  using RunStore::GetTracks;
  Result<std::vector<FrameRow>> GetFrames(int64_t run, const std::string& sequence) override;
  Result<std::vector<std::string>> GetSequences(int64_t run) override;
  Result<InputStats> GetInputStats() override;

  // Shared mode: RenewLeases, then ExpireLeases.
  Status Heartbeat() override;
  bool Shared() const override { return options_.shared; }

  // Shared mode: extends the lease of every running run this server holds; the number renewed.
  Result<int64_t> RenewLeases();
  // Shared mode: marks the running runs whose lease ran out interrupted (their server is gone);
  // the number marked.
  Result<int64_t> ExpireLeases();

 private:
  struct Closer {
    void operator()(pg_conn* c) const;
  };
  PostgresRunStore(std::unique_ptr<pg_conn, Closer> conn, Options options);
  // Inside a transaction: applies `change` (tags, note) to `run`, and checks the tag count.
  Status WriteMetadata(int64_t run, const RunMetadataChange& change, const std::string& what);
  std::unique_ptr<pg_conn, Closer> conn_;
  Options options_;
};

}  // namespace cdkf::storage
