#include "cdkf/storage/postgres_run_store.h"

#include <libpq-fe.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "cdkf/storage/track_codec.h"
#include "row_mapping.h"

namespace cdkf::storage {

namespace internal {
struct Migration {
  int version;
  const char* name;
  const char* sql;
};
const std::vector<Migration>& EmbeddedPostgresMigrations();  // postgres_migrations_generated.cpp
}  // namespace internal

namespace {

// Advisory lock keys (any two int64 the project owns): the migration lock, held by a transaction,
// and the server lock, held by a server's session.
constexpr int64_t kMigrationLock = 0x63646b66'0001;  // "cdkf" 1
constexpr int64_t kServerLock = 0x63646b66'0002;     // "cdkf" 2
constexpr const char* kNow =
    "to_char(clock_timestamp() AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')";

using internal::RunName;
using internal::TagMerger;

// A query parameter in text format (or binary for bytea); nullopt is NULL.
struct Param {
  std::optional<std::string> value;
  bool binary = false;
};
Param P(std::string v) { return Param{std::move(v), false}; }
Param P(int64_t v) { return Param{std::to_string(v), false}; }
Param P(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return Param{std::string(buf), false};
}
Param Bytes(std::string_view v) { return Param{std::string(v), true}; }

struct ResultCloser {
  void operator()(PGresult* r) const { PQclear(r); }
};
using PgResult = std::unique_ptr<PGresult, ResultCloser>;

// The failed result's error as a Status naming `what`: a violated constraint (SQLSTATE class 23)
// is InvalidArgument, everything else IoError (a full disk is 53100, a lost connection 08xxx).
Status ErrorOf(PGconn* conn, const PGresult* r, const std::string& what) {
  const char* state = r != nullptr ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const char* primary = r != nullptr ? PQresultErrorField(r, PG_DIAG_MESSAGE_PRIMARY) : nullptr;
  const char* detail = r != nullptr ? PQresultErrorField(r, PG_DIAG_MESSAGE_DETAIL) : nullptr;
  std::string msg = what + ": ";
  if (primary != nullptr) {
    msg += primary;
    if (detail != nullptr) msg += std::string(" (") + detail + ")";
  } else {
    std::string text = PQerrorMessage(conn);
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    msg += text;
  }
  if (state != nullptr) msg += std::string(" (SQLSTATE ") + state + ")";
  if (state != nullptr && state[0] == '2' && state[1] == '3') {
    return Status::InvalidArgument(std::move(msg));
  }
  return Status::IoError(std::move(msg));
}

Result<PgResult> Exec(PGconn* conn, const std::string& sql, const std::vector<Param>& params,
                      const std::string& what) {
  std::vector<const char*> values(params.size());
  std::vector<int> lengths(params.size()), formats(params.size());
  for (size_t i = 0; i < params.size(); ++i) {
    values[i] = params[i].value ? params[i].value->data() : nullptr;
    lengths[i] = params[i].value ? static_cast<int>(params[i].value->size()) : 0;
    formats[i] = params[i].binary ? 1 : 0;
  }
  PgResult r(PQexecParams(conn, sql.c_str(), static_cast<int>(params.size()), nullptr,
                          values.data(), lengths.data(), formats.data(), 0));
  const ExecStatusType st = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return ErrorOf(conn, r.get(), what);
  return r;
}

// A statement without parameters and results (BEGIN, COMMIT, a migration's several statements).
Status Run(PGconn* conn, const std::string& sql, const std::string& what) {
  PgResult r(PQexec(conn, sql.c_str()));
  const ExecStatusType st = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return ErrorOf(conn, r.get(), what);
  return Status::Ok();
}

// A transaction that rolls back unless committed.
class Transaction {
 public:
  static Result<Transaction> Begin(PGconn* conn, const std::string& what) {
    CDKF_RETURN_IF_ERROR(Run(conn, "BEGIN", what + ": begin"));
    return Transaction(conn);
  }
  Transaction(Transaction&& o) noexcept : conn_(std::exchange(o.conn_, nullptr)) {}
  Transaction& operator=(Transaction&&) = delete;
  ~Transaction() {
    if (conn_ != nullptr) (void)Run(conn_, "ROLLBACK", "rollback");
  }
  Status Commit(const std::string& what) {
    PGconn* c = std::exchange(conn_, nullptr);
    return Run(c, "COMMIT", what + ": commit");
  }

 private:
  explicit Transaction(PGconn* conn) : conn_(conn) {}
  PGconn* conn_;
};

std::string Text(const PGresult* r, int row, int col) {
  return PQgetisnull(r, row, col) ? std::string() : std::string(PQgetvalue(r, row, col));
}
int64_t Int(const PGresult* r, int row, int col) {
  return PQgetisnull(r, row, col) ? 0 : std::strtoll(PQgetvalue(r, row, col), nullptr, 10);
}
int CountOf(const PGresult* r, int row, int col) {  // NULL: -1
  return PQgetisnull(r, row, col) ? -1 : static_cast<int>(Int(r, row, col));
}
double Real(const PGresult* r, int row, int col) {
  return std::strtod(PQgetvalue(r, row, col), nullptr);
}

// Row `row` of `r` as the column reader of the shared row mapping (row_mapping.h).
struct PgRow {
  const PGresult* r;
  int row;
  std::string Text(int col) const { return storage::Text(r, row, col); }
  int64_t Int64(int col) const { return Int(r, row, col); }
  double Double(int col) const { return Real(r, row, col); }
  int Count(int col) const { return CountOf(r, row, col); }
};

// Merges the rows (run_id, key, value) of `r`, ordered by run_id, into `tags`' runs.
void ReadTags(const PGresult* r, TagMerger& tags) {
  for (int i = 0; i < PQntuples(r); ++i) {
    if (!tags.Add(Int(r, i, 0), Text(r, i, 1), Text(r, i, 2))) break;
  }
}

Status CheckRunExists(PGconn* conn, int64_t run, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(PgResult r, Exec(conn, "SELECT 1 FROM runs WHERE id = $1", {P(run)}, what));
  if (PQntuples(r.get()) == 0) {
    return Status::NotFound(what + ": no run with id " + std::to_string(run));
  }
  return Status::Ok();
}

// A PostgreSQL array literal, element by element ("{1,NULL,\"0000\"}"): a batch's rows go in
// one INSERT ... SELECT FROM unnest(...) of one array per column, a short statement whatever the
// batch's size (benchmarks/README.md, "Storage: measurements behind the design").
class ArrayText {
 public:
  void Add(int64_t v) { Next() += std::to_string(v); }
  void Add(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    Next() += buf;
  }
  void AddCount(int v) {  // -1: NULL
    if (v < 0) {
      Next() += "NULL";
    } else {
      Add(static_cast<int64_t>(v));
    }
  }
  // A bytea element: its hex form "\\x..." (the array literal's escape of "\x...").
  void AddBytes(std::string_view v) {
    static constexpr char kDigits[] = "0123456789abcdef";
    std::string& t = Next();
    t += "\"\\\\x";
    for (const char c : v) {
      t += kDigits[static_cast<unsigned char>(c) >> 4];
      t += kDigits[static_cast<unsigned char>(c) & 15];
    }
    t += '"';
  }
  void AddText(const std::string& v) {
    std::string& t = Next();
    t += '"';
    for (const char c : v) {
      if (c == '"' || c == '\\') t += '\\';
      t += c;
    }
    t += '"';
  }
  Param Done() const { return P("{" + text_ + "}"); }

 private:
  std::string& Next() {
    if (!text_.empty()) text_ += ',';
    return text_;
  }
  std::string text_;
};

// A bytea column of a text-format result, as its bytes.
Result<std::string> ByteaOf(const PGresult* r, int row, int col, const std::string& what) {
  size_t size = 0;
  unsigned char* bytes =
      PQunescapeBytea(reinterpret_cast<const unsigned char*>(PQgetvalue(r, row, col)), &size);
  if (bytes == nullptr) return Status::Corruption(what + ": a stored value is not bytea");
  std::string out(reinterpret_cast<const char*>(bytes), size);
  PQfreemem(bytes);
  return out;
}

// cdkf_store_input's input parameters: manifest, part digests, part bytes (all NULL: none).
std::vector<Param> InputParams(const EncodedInput* input) {
  if (input == nullptr) return {Param{}, Param{}, Param{}};
  ArrayText sha, data;
  for (const InputPart& p : input->parts) {
    sha.AddBytes(p.sha256);
    data.AddBytes(p.data);
  }
  return {Bytes(input->manifest), sha.Done(), data.Done()};
}

// cdkf_store_track_blocks' parameters: sequence, first and last frame, tracks, data.
std::vector<Param> BlockParams(const std::vector<TrackBlock>& blocks) {
  ArrayText seq, first, last, tracks, data;
  for (const TrackBlock& b : blocks) {
    seq.AddText(b.sequence);
    first.Add(static_cast<int64_t>(b.first_frame));
    last.Add(static_cast<int64_t>(b.last_frame));
    tracks.Add(b.tracks);
    data.AddBytes(b.data);
  }
  return {seq.Done(), first.Done(), last.Done(), tracks.Done(), data.Done()};
}

// Migration 005's second half, in its transaction (its script renamed the old tables): every
// stored input into parts and a manifest, every track row into its batch's block, and the old
// tables dropped. Read in pages (of batches, of runs), so a large database is not one result.
Status MoveLegacyInputsAndTracks(PGconn* conn, const std::string& what) {
  int64_t after_run = 0, after_batch = -1;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(
        PgResult r, Exec(conn,
                         "SELECT run_id, batch, input FROM legacy_batch_inputs WHERE (run_id, "
                         "batch) > ($1, $2) ORDER BY run_id, batch LIMIT 64",
                         {P(after_run), P(after_batch)}, what + ": read the stored inputs"));
    if (PQntuples(r.get()) == 0) break;
    for (int i = 0; i < PQntuples(r.get()); ++i) {
      after_run = Int(r.get(), i, 0);
      after_batch = Int(r.get(), i, 1);
      const std::string at = what + ": the input of batch " + std::to_string(after_batch) +
                             " of run " + std::to_string(after_run);
      CDKF_ASSIGN_OR_RETURN(std::string bytes, ByteaOf(r.get(), i, 2, at));
      const EncodedInput input = MigrateLegacyInput(bytes);
      const std::vector<Param> in = InputParams(&input);
      CDKF_RETURN_IF_ERROR(Exec(conn, "SELECT cdkf_store_input($1, $2, $3, $4, $5)",
                                {P(after_run), P(after_batch), in[0], in[1], in[2]}, at)
                               .status());
    }
  }
  CDKF_ASSIGN_OR_RETURN(
      PgResult runs,
      Exec(conn, "SELECT DISTINCT run_id FROM legacy_tracks ORDER BY run_id", {}, what));
  int64_t moved = 0;
  for (int k = 0; k < PQntuples(runs.get()); ++k) {
    const int64_t run = Int(runs.get(), k, 0);
    CDKF_ASSIGN_OR_RETURN(
        PgResult r,
        Exec(conn,
             std::string("SELECT f.batch, ") + internal::kLegacyTrackColumns +
                 " FROM legacy_tracks t JOIN frames f ON f.run_id = t.run_id AND f.sequence = "
                 "t.sequence AND f.frame = t.frame WHERE t.run_id = $1 ORDER BY f.batch, "
                 "t.sequence, t.frame, t.ordinal NULLS FIRST, t.track_id",
             {P(run)}, what + ": read the stored tracks of run " + std::to_string(run)));
    std::vector<TrackRow> rows;
    int64_t batch = -1;
    auto flush = [&]() -> Status {
      if (rows.empty()) return Status::Ok();
      std::vector<const TrackRow*> pointers;
      for (const TrackRow& t : rows) pointers.push_back(&t);
      const std::vector<Param> b = BlockParams(EncodeTrackBlocks(pointers));
      CDKF_RETURN_IF_ERROR(Exec(conn, "SELECT cdkf_store_track_blocks($1, $2, $3, $4, $5, $6, $7)",
                                {P(run), P(batch), b[0], b[1], b[2], b[3], b[4]},
                                what + ": the tracks of batch " + std::to_string(batch) +
                                    " of run " + std::to_string(run))
                               .status());
      moved += static_cast<int64_t>(rows.size());
      rows.clear();
      return Status::Ok();
    };
    for (int i = 0; i < PQntuples(r.get()); ++i) {
      if (Int(r.get(), i, 0) != batch) {
        CDKF_RETURN_IF_ERROR(flush());
        batch = Int(r.get(), i, 0);
      }
      rows.push_back(internal::ReadLegacyTrackRow(PgRow{r.get(), i}, 1));
    }
    CDKF_RETURN_IF_ERROR(flush());
  }
  CDKF_ASSIGN_OR_RETURN(PgResult count, Exec(conn, "SELECT count(*) FROM legacy_tracks", {}, what));
  if (Int(count.get(), 0, 0) != moved) {
    return Status::Corruption(what + ": " + std::to_string(Int(count.get(), 0, 0) - moved) +
                              " stored tracks belong to no stored frame");
  }
  return Run(conn, "DROP TABLE legacy_batch_inputs; DROP TABLE legacy_tracks;",
             what + ": drop the old tables");
}

Status Migrate(PGconn* conn, const std::string& what) {
  const std::string step = what + ": migrate the schema";
  CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn, step));
  CDKF_RETURN_IF_ERROR(
      Exec(conn, "SELECT pg_advisory_xact_lock($1)", {P(kMigrationLock)}, step).status());
  CDKF_RETURN_IF_ERROR(
      Run(conn, "CREATE TABLE IF NOT EXISTS cdkf_schema (version INTEGER NOT NULL)", step));
  CDKF_ASSIGN_OR_RETURN(PgResult v,
                        Exec(conn, "SELECT COALESCE(MAX(version), 0) FROM cdkf_schema", {}, step));
  const int version = static_cast<int>(Int(v.get(), 0, 0));
  if (version > PostgresRunStore::KnownSchemaVersion()) {
    return Status::InvalidArgument(
        what + ": schema version " + std::to_string(version) + " is newer than " +
        std::to_string(PostgresRunStore::KnownSchemaVersion()) + ", the newest this build knows");
  }
  for (const internal::Migration& m : internal::EmbeddedPostgresMigrations()) {
    if (m.version <= version) continue;
    CDKF_RETURN_IF_ERROR(Run(conn, m.sql, step + " (" + m.name + ")"));
    if (m.version == 5) {
      CDKF_RETURN_IF_ERROR(MoveLegacyInputsAndTracks(conn, step + " (" + m.name + ")"));
    }
    CDKF_RETURN_IF_ERROR(Exec(conn, "INSERT INTO cdkf_schema (version) VALUES ($1)",
                              {P(static_cast<int64_t>(m.version))}, step)
                             .status());
  }
  return tx.Commit(step);
}

}  // namespace

void PostgresRunStore::Closer::operator()(pg_conn* c) const { PQfinish(c); }

PostgresRunStore::PostgresRunStore(std::unique_ptr<pg_conn, Closer> conn, Options options)
    : conn_(std::move(conn)), options_(std::move(options)) {}
PostgresRunStore::PostgresRunStore(PostgresRunStore&&) noexcept = default;
PostgresRunStore& PostgresRunStore::operator=(PostgresRunStore&&) noexcept = default;
PostgresRunStore::~PostgresRunStore() = default;

int PostgresRunStore::KnownSchemaVersion() {
  const auto& m = internal::EmbeddedPostgresMigrations();
  return m.empty() ? 0 : m.back().version;
}

Result<PostgresRunStore> PostgresRunStore::Open(const std::string& conninfo,
                                                const Options& options) {
  const std::string what = "open the PostgreSQL run store";
  std::unique_ptr<pg_conn, Closer> conn(PQconnectdb(conninfo.c_str()));
  if (!conn || PQstatus(conn.get()) != CONNECTION_OK) {
    std::string text = conn ? PQerrorMessage(conn.get()) : "out of memory";
    while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
    return Status::IoError(what + ": cannot connect: " + text);
  }
  PGconn* c = conn.get();
  // Who holds the server lock, as others see it (pg_stat_activity.application_name).
  char host[256] = "unknown";
  (void)::gethostname(host, sizeof host - 1);
  const std::string me = "cdkf-server " + std::string(host) + " pid " + std::to_string(::getpid());
  CDKF_RETURN_IF_ERROR(
      Exec(c, "SELECT set_config('application_name', $1, false)", {P(me)}, what).status());
  // No NOTICEs on stderr ("relation cdkf_schema already exists, skipping").
  CDKF_RETURN_IF_ERROR(Run(c, "SET client_min_messages = warning", what));
  CDKF_RETURN_IF_ERROR(Migrate(c, what));
  if (options.exclusive && !options.shared) {
    CDKF_ASSIGN_OR_RETURN(PgResult got,
                          Exec(c, "SELECT pg_try_advisory_lock($1)", {P(kServerLock)}, what));
    if (Text(got.get(), 0, 0) != "t") {
      // objid holds the key's low 32 bits, classid the high ones (pg_locks).
      Result<PgResult> holder = Exec(
          c,
          "SELECT a.application_name, host(a.client_addr) FROM pg_locks l JOIN pg_stat_activity "
          "a ON a.pid = l.pid WHERE l.locktype = 'advisory' AND l.granted AND l.classid = $1 "
          "AND l.objid = $2",
          {P(kServerLock >> 32), P(kServerLock & 0xffffffff)}, what);
      std::string who = "unknown";
      if (holder.ok() && PQntuples(holder->get()) > 0) {
        who = Text(holder->get(), 0, 0);
        if (const std::string addr = Text(holder->get(), 0, 1); !addr.empty()) {
          who += " from " + addr;
        }
      }
      return Status::IoError("the PostgreSQL database is in use by another cdkf-server (" + who +
                             "): a database has one server at a time");
    }
    CDKF_RETURN_IF_ERROR(Run(c, "UPDATE runs SET status = 'interrupted' WHERE status = 'running'",
                             what + ": mark runs left running as interrupted"));
  }
  if (options.shared) {
    if (options.server_id.empty()) {
      return Status::InvalidArgument(what + ": a shared open needs a server id");
    }
    CDKF_RETURN_IF_ERROR(
        Run(c,
            "UPDATE runs SET status = 'interrupted' WHERE status = 'running' AND (lease_until IS "
            "NULL OR lease_until < now())",
            what + ": mark runs of servers gone as interrupted"));
  }
  return PostgresRunStore(std::move(conn), options);
}

Result<int64_t> PostgresRunStore::BeginRun(const RunInfo& info) {
  const std::string what = "begin run \"" + info.name + "\"";
  CDKF_RETURN_IF_ERROR(internal::ValidateNewRun(info, what));
  CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn_.get(), what));
  std::vector<Param> params;
  (void)internal::ForEachRunInfoValue(info, [&](int, const auto& v) {
    params.push_back(P(v));
    return Status::Ok();
  });
  params.push_back(P(options_.server_id));
  params.push_back(P(static_cast<int64_t>(options_.lease.count())));
  const int server = internal::kRunInfoValues + 1, lease = internal::kRunInfoValues + 2;
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(),
           std::string("INSERT INTO runs (") + internal::kRunInfoColumns +
               ", status, created, server, lease_until) VALUES (" +
               internal::Placeholders('$', 1, internal::kRunInfoValues) + ", 'running', " + kNow +
               ", $" + std::to_string(server) + ", now() + make_interval(secs => $" +
               std::to_string(lease) + ")) RETURNING id",
           params, what));
  const int64_t id = Int(r.get(), 0, 0);
  CDKF_RETURN_IF_ERROR(WriteMetadata(id, internal::InitialMetadata(info), what));
  CDKF_RETURN_IF_ERROR(tx.Commit(what));
  return id;
}

Status PostgresRunStore::WriteMetadata(int64_t run, const RunMetadataChange& change,
                                       const std::string& what) {
  PGconn* c = conn_.get();
  for (const auto& [key, value] : change.set_tags) {
    CDKF_RETURN_IF_ERROR(Exec(c,
                              "INSERT INTO run_tags (run_id, key, value) VALUES ($1, $2, $3) "
                              "ON CONFLICT (run_id, key) DO UPDATE SET value = excluded.value",
                              {P(run), P(key), P(value)}, what + ": tag " + key)
                             .status());
  }
  for (const std::string& key : change.remove_tags) {
    CDKF_RETURN_IF_ERROR(Exec(c, "DELETE FROM run_tags WHERE run_id = $1 AND key = $2",
                              {P(run), P(key)}, what + ": remove tag " + key)
                             .status());
  }
  if (change.note) {
    CDKF_RETURN_IF_ERROR(Exec(c, "UPDATE runs SET note = $2 WHERE id = $1",
                              {P(run), P(*change.note)}, what + ": note")
                             .status());
  }
  CDKF_ASSIGN_OR_RETURN(PgResult n,
                        Exec(c, "SELECT count(*) FROM run_tags WHERE run_id = $1", {P(run)}, what));
  if (Int(n.get(), 0, 0) > static_cast<int64_t>(kMaxTagsPerRun)) {
    return Status::InvalidArgument(what + ": the run would have " +
                                   std::to_string(Int(n.get(), 0, 0)) + " tags, more than " +
                                   std::to_string(kMaxTagsPerRun));
  }
  return Status::Ok();
}

Status PostgresRunStore::UpdateRun(int64_t run, const RunMetadataChange& change) {
  const std::string what = "update " + RunName(run);
  CDKF_RETURN_IF_ERROR(ValidateChange(change, what));
  CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn_.get(), what));
  // The run's row locked: two updates of one run's tags count them one after the other.
  CDKF_ASSIGN_OR_RETURN(
      PgResult r, Exec(conn_.get(), "SELECT 1 FROM runs WHERE id = $1 FOR UPDATE", {P(run)}, what));
  if (PQntuples(r.get()) == 0) {
    return Status::NotFound(what + ": no run with id " + std::to_string(run));
  }
  CDKF_RETURN_IF_ERROR(WriteMetadata(run, change, what));
  return tx.Commit(what);
}

Status PostgresRunStore::DeleteRun(int64_t run) {
  const std::string what = "delete " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn_.get(), what));
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(), "SELECT status FROM runs WHERE id = $1 FOR UPDATE", {P(run)}, what));
  if (PQntuples(r.get()) == 0) {
    return Status::NotFound(what + ": no run with id " + std::to_string(run));
  }
  if (Text(r.get(), 0, 0) == RunStatusName(RunStatus::kRunning)) {
    return Status::InvalidArgument(what + ": the run is running; abort it first");
  }
  // The foreign keys cascade from runs: batches, inputs, frames, tracks and tags go too.
  CDKF_RETURN_IF_ERROR(
      Exec(conn_.get(), "DELETE FROM runs WHERE id = $1", {P(run)}, what).status());
  return tx.Commit(what);
}

Result<RunStore::CommitResult> PostgresRunStore::CommitBatch(int64_t run, int64_t batch,
                                                             const std::vector<FrameRow>& frames,
                                                             const EncodedInput* input) {
  const std::string what = "commit batch " + std::to_string(batch) + " of " + RunName(run);
  CDKF_RETURN_IF_ERROR(ValidateBatch(frames, what));
  ArrayText f_seq, f_frame, f_detections, f_fused, f_tracks, f_tp, f_fp, f_fn, f_ids, f_ms;
  for (const FrameRow& f : frames) {
    f_seq.AddText(f.sequence);
    f_frame.Add(static_cast<int64_t>(f.frame));
    f_detections.Add(static_cast<int64_t>(f.detections));
    f_fused.Add(static_cast<int64_t>(f.fused));
    f_tracks.Add(static_cast<int64_t>(f.tracks));
    f_tp.AddCount(f.tp);
    f_fp.AddCount(f.fp);
    f_fn.AddCount(f.fn);
    f_ids.AddCount(f.ids);
    f_ms.Add(f.processing_ms);
  }
  std::vector<Param> in = InputParams(input);
  std::vector<Param> blocks = BlockParams(EncodeTrackBlocks(frames));
  // One round trip, one transaction (schema/sql/postgresql/005_inputs_stored_once.sql).
  std::string call = "SELECT cdkf_commit_batch($1";
  for (int k = 2; k <= 21; ++k) call += ", $" + std::to_string(k);
  call += ")";
  CDKF_ASSIGN_OR_RETURN(PgResult r, Exec(conn_.get(), call,
                                         {P(options_.server_id),
                                          P(run),
                                          P(batch),
                                          in[0],
                                          in[1],
                                          in[2],
                                          f_seq.Done(),
                                          f_frame.Done(),
                                          f_detections.Done(),
                                          f_fused.Done(),
                                          f_tracks.Done(),
                                          f_tp.Done(),
                                          f_fp.Done(),
                                          f_fn.Done(),
                                          f_ids.Done(),
                                          f_ms.Done(),
                                          blocks[0],
                                          blocks[1],
                                          blocks[2],
                                          blocks[3],
                                          blocks[4]},
                                         what));
  const std::string outcome = Text(r.get(), 0, 0);
  if (outcome == "committed") return CommitResult::kCommitted;
  if (outcome == "duplicate") return CommitResult::kAlreadyCommitted;
  if (outcome == "missing") {
    return Status::NotFound(what + ": no run with id " + std::to_string(run));
  }
  if (outcome.rfind("server:", 0) == 0) {
    return Status::InvalidArgument(what + ": the run is held by server " + outcome.substr(7) +
                                   " now (this server's lease on it ran out)");
  }
  if (outcome.rfind("status:", 0) == 0) {
    return Status::InvalidArgument(what + ": the run is " + outcome.substr(7) + ", not running");
  }
  return Status::Corruption(what + ": cdkf_commit_batch returned '" + outcome + "'");
}

Result<std::vector<StoredBatch>> PostgresRunStore::GetBatches(int64_t run) {
  const std::string what = "get batches of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(conn_.get(), run, what));
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(),
           "SELECT b.batch, b.frames, i.manifest IS NOT NULL, i.manifest FROM batches b "
           "LEFT JOIN batch_inputs i ON i.run_id = b.run_id AND i.batch = b.batch "
           "WHERE b.run_id = $1 ORDER BY b.batch",
           {P(run)}, what));
  CDKF_ASSIGN_OR_RETURN(
      PgResult parts, Exec(conn_.get(),
                           "SELECT p.batch, o.sha256, o.data FROM batch_parts p JOIN input_objects "
                           "o ON o.id = p.object_id WHERE p.run_id = $1 ORDER BY p.batch, "
                           "p.position",
                           {P(run)}, what));
  std::map<int64_t, std::vector<InputPart>> parts_of;
  for (int i = 0; i < PQntuples(parts.get()); ++i) {
    InputPart part;
    CDKF_ASSIGN_OR_RETURN(part.sha256, ByteaOf(parts.get(), i, 1, what));
    CDKF_ASSIGN_OR_RETURN(part.data, ByteaOf(parts.get(), i, 2, what));
    parts_of[Int(parts.get(), i, 0)].push_back(std::move(part));
  }
  std::vector<StoredBatch> out;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    StoredBatch b;
    b.batch = Int(r.get(), i, 0);
    b.frames = Int(r.get(), i, 1);
    b.has_input = Text(r.get(), i, 2) == "t";
    if (b.has_input) {
      const std::string at = what + ": batch " + std::to_string(b.batch);
      CDKF_ASSIGN_OR_RETURN(std::string manifest, ByteaOf(r.get(), i, 3, at));
      CDKF_ASSIGN_OR_RETURN(b.input, DecodeStoredInput(manifest, parts_of[b.batch], at));
    }
    out.push_back(std::move(b));
  }
  return out;
}

Status PostgresRunStore::ReopenRun(int64_t run) {
  const std::string what = "reopen " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(),
           "UPDATE runs SET status = 'running', finished = NULL, evaluation_json = "
           "NULL, server = $2, lease_until = now() + make_interval(secs => $3) WHERE "
           "id = $1 AND (status IN ('interrupted', 'failed') OR (status = 'running' "
           "AND $2 <> '' AND lease_until < now())) RETURNING id",
           {P(run), P(options_.server_id), P(static_cast<int64_t>(options_.lease.count()))}, what));
  if (PQntuples(r.get()) == 0) {
    CDKF_ASSIGN_OR_RETURN(RunRow row, GetRun(run));
    return Status::InvalidArgument(what + ": the run is " + std::string(RunStatusName(row.status)) +
                                   "; only an interrupted or failed run can be resumed");
  }
  return Status::Ok();
}

Status PostgresRunStore::FinishRun(int64_t run, RunStatus status,
                                   const std::string& evaluation_json) {
  const std::string what = "finish " + RunName(run) + " as " + std::string(RunStatusName(status));
  if (status == RunStatus::kRunning) {
    return Status::InvalidArgument(what + ": a run cannot be finished as running");
  }
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(),
           std::string("UPDATE runs SET status = $2, evaluation_json = $3, finished = ") + kNow +
               " WHERE id = $1 AND status = 'running' RETURNING id",
           {P(run), P(std::string(RunStatusName(status))), P(evaluation_json)}, what));
  if (PQntuples(r.get()) == 0) {
    CDKF_ASSIGN_OR_RETURN(RunRow row, GetRun(run));
    return Status::InvalidArgument(what + ": the run is " + std::string(RunStatusName(row.status)) +
                                   ", not running");
  }
  return Status::Ok();
}

namespace {

// The WHERE clause of a RunFilter, its parameters appended to *params.
std::string RunFilterWhere(const RunFilter& filter, std::vector<Param>* params) {
  std::string sql =
      " WHERE ($1 = '' OR strpos(name, $1) > 0) AND ($2 = '' OR preset = $2) AND ($3::text IS "
      "NULL OR status = $3) AND ($4 = '' OR created >= $4) AND ($5 = '' OR strpos(dataset, $5) > "
      "0) AND ($6 = '' OR owner = $6) AND id > $7";
  *params = {P(filter.name),
             P(filter.preset),
             filter.status ? P(std::string(RunStatusName(*filter.status))) : Param{},
             P(filter.since),
             P(filter.dataset),
             P(filter.owner),
             P(filter.after_id)};
  for (const auto& [key, value] : filter.tags) {
    const std::string k = std::to_string(params->size() + 1),
                      v = std::to_string(params->size() + 2);
    sql += " AND EXISTS (SELECT 1 FROM run_tags t WHERE t.run_id = runs.id AND t.key = $" + k +
           " AND ($" + v + "::text IS NULL OR t.value = $" + v + "))";
    params->push_back(P(key));
    params->push_back(value ? P(*value) : Param{});
  }
  return sql;
}

}  // namespace

Result<std::vector<RunRow>> PostgresRunStore::ListRuns(const RunFilter& filter) {
  const std::string what = "list runs";
  if (filter.limit < 0 || filter.offset < 0) {
    return Status::InvalidArgument(what + ": limit and offset must not be negative");
  }
  std::vector<Param> params;
  std::string sql = std::string("SELECT ") + internal::kRunColumns + " FROM runs" +
                    RunFilterWhere(filter, &params) + " ORDER BY id" +
                    (filter.descending ? " DESC" : "");
  // LIMIT NULL is no limit.
  sql += " LIMIT $" + std::to_string(params.size() + 1) + "::bigint OFFSET $" +
         std::to_string(params.size() + 2) + "::bigint";
  params.push_back(filter.limit == 0 ? Param{} : P(filter.limit));
  params.push_back(P(filter.offset));
  CDKF_ASSIGN_OR_RETURN(PgResult r, Exec(conn_.get(), sql, params, what));
  std::vector<RunRow> runs;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    Result<RunRow> row = internal::ReadRunRow(PgRow{r.get(), i});
    if (!row.ok()) return row.status().WithPrefix(what);
    runs.push_back(std::move(*row));
  }
  if (!runs.empty()) {
    // The tags of the page's ids only.
    TagMerger merger(&runs);
    CDKF_ASSIGN_OR_RETURN(
        PgResult tags,
        Exec(conn_.get(),
             "SELECT run_id, key, value FROM run_tags WHERE run_id BETWEEN $1 AND $2 ORDER BY "
             "run_id, key",
             {P(merger.first_id()), P(merger.last_id())}, what + ": tags"));
    ReadTags(tags.get(), merger);
  }
  return runs;
}

Result<int64_t> PostgresRunStore::CountRuns(const RunFilter& filter) {
  const std::string what = "count runs";
  std::vector<Param> params;
  const std::string sql = "SELECT count(*) FROM runs" + RunFilterWhere(filter, &params);
  CDKF_ASSIGN_OR_RETURN(PgResult r, Exec(conn_.get(), sql, params, what));
  if (PQntuples(r.get()) != 1) return Status::Internal(what + ": count(*) returned no row");
  return Int(r.get(), 0, 0);
}

Result<RunRow> PostgresRunStore::GetRun(int64_t run) {
  const std::string what = "get " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(), std::string("SELECT ") + internal::kRunColumns + " FROM runs WHERE id = $1",
           {P(run)}, what));
  if (PQntuples(r.get()) == 0) {
    return Status::NotFound(what + ": no run with id " + std::to_string(run));
  }
  Result<RunRow> row = internal::ReadRunRow(PgRow{r.get(), 0});
  if (!row.ok()) return row.status().WithPrefix(what);
  std::vector<RunRow> one{std::move(*row)};
  TagMerger merger(&one);
  CDKF_ASSIGN_OR_RETURN(PgResult tags,
                        Exec(conn_.get(),
                             "SELECT run_id, key, value FROM run_tags WHERE run_id = $1 ORDER "
                             "BY key",
                             {P(run)}, what + ": tags"));
  ReadTags(tags.get(), merger);
  return std::move(one.front());
}

Result<std::string> PostgresRunStore::GetEvaluation(int64_t run) {
  const std::string what = "get the evaluation of " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(), "SELECT evaluation_json FROM runs WHERE id = $1", {P(run)}, what));
  if (PQntuples(r.get()) == 0) {
    return Status::NotFound(what + ": no run with id " + std::to_string(run));
  }
  if (PQgetisnull(r.get(), 0, 0)) {
    return Status::NotFound(what + ": the run has no evaluation (not finished)");
  }
  return Text(r.get(), 0, 0);
}

Result<std::vector<TrackRow>> PostgresRunStore::GetTracks(int64_t run, const std::string& sequence,
                                                          std::optional<int> frame) {
  const std::string what = "get tracks of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(conn_.get(), run, what));
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(),
           "SELECT batch, data FROM track_blocks WHERE run_id = $1 AND sequence = $2 AND "
           "($3::integer IS NULL OR (first_frame <= $3 AND last_frame >= $3)) "
           "ORDER BY first_frame, batch",
           {P(run), P(sequence), frame ? P(static_cast<int64_t>(*frame)) : Param{}}, what));
  std::vector<TrackRow> out;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    const std::string at = what + ": batch " + Text(r.get(), i, 0);
    CDKF_ASSIGN_OR_RETURN(std::string data, ByteaOf(r.get(), i, 1, at));
    CDKF_ASSIGN_OR_RETURN(std::vector<TrackRow> block, DecodeTrackBlock(data, sequence, at));
    AppendTracks(std::move(block), frame, &out);
  }
  SortTracksByFrame(&out);
  return out;
}

Result<std::vector<FrameRow>> PostgresRunStore::GetFrames(int64_t run,
                                                          const std::string& sequence) {
  const std::string what = "get frames of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(conn_.get(), run, what));
  CDKF_ASSIGN_OR_RETURN(PgResult r,
                        Exec(conn_.get(),
                             std::string("SELECT ") + internal::kFrameColumns +
                                 " FROM frames WHERE run_id = $1 AND sequence = $2 ORDER BY frame",
                             {P(run), P(sequence)}, what));
  std::vector<FrameRow> out;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    out.push_back(internal::ReadFrameRow(PgRow{r.get(), i}, sequence));
  }
  return out;
}

Result<std::vector<std::string>> PostgresRunStore::GetSequences(int64_t run) {
  const std::string what = "get the sequences of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(conn_.get(), run, what));
  // COLLATE "C": byte order, as SQLite sorts, whatever the database's locale.
  CDKF_ASSIGN_OR_RETURN(PgResult r,
                        Exec(conn_.get(),
                             "SELECT DISTINCT sequence COLLATE \"C\" AS s FROM frames WHERE "
                             "run_id = $1 ORDER BY s",
                             {P(run)}, what));
  std::vector<std::string> out;
  for (int i = 0; i < PQntuples(r.get()); ++i) out.push_back(Text(r.get(), i, 0));
  return out;
}

Status PostgresRunStore::Heartbeat() {
  if (!options_.shared) return Status::Ok();
  CDKF_RETURN_IF_ERROR(RenewLeases().status());
  return ExpireLeases().status();
}

Result<int64_t> PostgresRunStore::RenewLeases() {
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(),
           "UPDATE runs SET lease_until = now() + make_interval(secs => $2) WHERE server = $1 AND "
           "status = 'running'",
           {P(options_.server_id), P(static_cast<int64_t>(options_.lease.count()))},
           "renew the leases of server " + options_.server_id));
  return static_cast<int64_t>(std::strtoll(PQcmdTuples(r.get()), nullptr, 10));
}

Result<int64_t> PostgresRunStore::ExpireLeases() {
  CDKF_ASSIGN_OR_RETURN(PgResult r,
                        Exec(conn_.get(),
                             "UPDATE runs SET status = 'interrupted' WHERE status = 'running' AND "
                             "lease_until < now()",
                             {}, "mark runs whose lease ran out as interrupted"));
  return static_cast<int64_t>(std::strtoll(PQcmdTuples(r.get()), nullptr, 10));
}

Result<InputStats> PostgresRunStore::GetInputStats() {
  const std::string what = "count the stored inputs";
  CDKF_ASSIGN_OR_RETURN(PgResult r, Exec(conn_.get(),
                                         "SELECT count(*), coalesce(sum(octet_length(data)), 0), "
                                         "coalesce(sum(refs), 0) FROM input_objects",
                                         {}, what));
  return InputStats{Int(r.get(), 0, 0), Int(r.get(), 0, 1), Int(r.get(), 0, 2)};
}

}  // namespace cdkf::storage
