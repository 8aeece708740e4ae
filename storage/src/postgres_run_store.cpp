#include "cdkf/storage/postgres_run_store.h"

#include <libpq-fe.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <utility>
#include <vector>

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
constexpr const char* kRunColumns =
    "id, name, preset, config_json, dataset, protocol, iou, software_version, status, created, "
    "finished, frames, owner, credential_sha256, client_version, source_commit, note, agents";

std::string RunName(int64_t run) { return "run " + std::to_string(run); }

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

Result<RunRow> ReadRun(const PGresult* r, int row) {
  RunRow out;
  out.id = Int(r, row, 0);
  out.info.name = Text(r, row, 1);
  out.info.preset = Text(r, row, 2);
  out.info.config_json = Text(r, row, 3);
  out.info.dataset = Text(r, row, 4);
  out.info.protocol = Text(r, row, 5);
  out.info.iou = Real(r, row, 6);
  out.info.software_version = Text(r, row, 7);
  CDKF_ASSIGN_OR_RETURN(out.status, ParseRunStatus(Text(r, row, 8)));
  out.created = Text(r, row, 9);
  out.finished = Text(r, row, 10);
  out.frames = Int(r, row, 11);
  out.info.owner = Text(r, row, 12);
  out.info.credential_sha256 = Text(r, row, 13);
  out.info.client_version = Text(r, row, 14);
  out.info.source_commit = Text(r, row, 15);
  out.info.note = Text(r, row, 16);
  out.info.agents_json = Text(r, row, 17);
  return out;
}

// The tags of `runs` (ordered by id) from the rows (run_id, key, value) of `r`, ordered by run_id.
void ReadTags(const PGresult* r, std::vector<RunRow>* runs) {
  size_t at = 0;
  for (int i = 0; i < PQntuples(r) && at < runs->size(); ++i) {
    const int64_t id = Int(r, i, 0);
    while (at < runs->size() && (*runs)[at].id < id) ++at;
    if (at < runs->size() && (*runs)[at].id == id) (*runs)[at].info.tags[Text(r, i, 1)] = Text(r, i, 2);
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
// batch's size (a multi-row VALUES of 12 parameters a row took most of a commit to plan).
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
  CDKF_RETURN_IF_ERROR(CheckFinite(info.iou, "iou", what));
  CDKF_RETURN_IF_ERROR(ValidateRunMetadata(info, what));
  CDKF_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(conn_.get(), what));
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(),
           std::string("INSERT INTO runs (name, preset, config_json, dataset, protocol, iou, "
                       "software_version, owner, credential_sha256, client_version, "
                       "source_commit, note, agents, status, created, server, lease_until) VALUES "
                       "($1, $2, $3, $4, $5, $6, $7, $8, $9, $12, $13, $14, $15, 'running', ") +
               kNow + ", $10, now() + make_interval(secs => $11)) RETURNING id",
           {P(info.name), P(info.preset), P(info.config_json), P(info.dataset), P(info.protocol),
            P(info.iou), P(info.software_version), P(info.owner), P(info.credential_sha256),
            P(options_.server_id), P(static_cast<int64_t>(options_.lease.count())),
            P(info.client_version), P(info.source_commit), P(info.note), P(info.agents_json)},
           what));
  const int64_t id = Int(r.get(), 0, 0);
  RunMetadataChange tags;
  tags.set_tags = info.tags;
  CDKF_RETURN_IF_ERROR(WriteMetadata(id, tags, what));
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
  CDKF_ASSIGN_OR_RETURN(
      PgResult n, Exec(c, "SELECT count(*) FROM run_tags WHERE run_id = $1", {P(run)}, what));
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
                                                             std::string_view input) {
  const std::string what = "commit batch " + std::to_string(batch) + " of " + RunName(run);
  CDKF_RETURN_IF_ERROR(ValidateBatch(frames, what));
  ArrayText f_seq, f_frame, f_detections, f_fused, f_tracks, f_tp, f_fp, f_fn, f_ids, f_ms;
  ArrayText t_seq, t_frame, t_id, t_x, t_y, t_z, t_l, t_w, t_h, t_yaw, t_score, t_type;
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
    for (const TrackRow& t : f.track_rows) {
      t_seq.AddText(t.sequence);
      t_frame.Add(static_cast<int64_t>(t.frame));
      t_id.Add(static_cast<int64_t>(t.track_id));
      t_x.Add(t.box.x);
      t_y.Add(t.box.y);
      t_z.Add(t.box.z);
      t_l.Add(t.box.l);
      t_w.Add(t.box.w);
      t_h.Add(t.box.h);
      t_yaw.Add(t.box.yaw);
      t_score.Add(t.score);
      t_type.Add(static_cast<int64_t>(t.type));
    }
  }
  // One round trip, one transaction (schema/sql/postgresql/002_commit_function.sql).
  std::string call = "SELECT cdkf_commit_batch($1, $2, $3, $4";
  for (int k = 5; k <= 26; ++k) call += ", $" + std::to_string(k);
  call += ")";
  CDKF_ASSIGN_OR_RETURN(
      PgResult r,
      Exec(conn_.get(), call,
           {P(options_.server_id), P(run), P(batch), input.empty() ? Param{} : Bytes(input),
            f_seq.Done(),
            f_frame.Done(), f_detections.Done(), f_fused.Done(), f_tracks.Done(), f_tp.Done(),
            f_fp.Done(), f_fn.Done(), f_ids.Done(), f_ms.Done(), t_seq.Done(), t_frame.Done(),
            t_id.Done(), t_x.Done(), t_y.Done(), t_z.Done(), t_l.Done(), t_w.Done(), t_h.Done(),
            t_yaw.Done(), t_score.Done(), t_type.Done()},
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
      PgResult r, Exec(conn_.get(),
                       "SELECT b.batch, b.frames, i.input IS NOT NULL, i.input FROM batches b "
                       "LEFT JOIN batch_inputs i ON i.run_id = b.run_id AND i.batch = b.batch "
                       "WHERE b.run_id = $1 ORDER BY b.batch",
                       {P(run)}, what));
  std::vector<StoredBatch> out;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    StoredBatch b;
    b.batch = Int(r.get(), i, 0);
    b.frames = Int(r.get(), i, 1);
    b.has_input = Text(r.get(), i, 2) == "t";
    if (b.has_input) {
      size_t size = 0;
      unsigned char* bytes =
          PQunescapeBytea(reinterpret_cast<const unsigned char*>(PQgetvalue(r.get(), i, 3)), &size);
      if (bytes == nullptr) return Status::Corruption(what + ": batch input is not bytea");
      b.input.assign(reinterpret_cast<const char*>(bytes), size);
      PQfreemem(bytes);
    }
    out.push_back(std::move(b));
  }
  return out;
}

Status PostgresRunStore::ReopenRun(int64_t run) {
  const std::string what = "reopen " + RunName(run);
  CDKF_ASSIGN_OR_RETURN(
      PgResult r, Exec(conn_.get(),
                       "UPDATE runs SET status = 'running', finished = NULL, evaluation_json = "
                       "NULL, server = $2, lease_until = now() + make_interval(secs => $3) WHERE "
                       "id = $1 AND (status IN ('interrupted', 'failed') OR (status = 'running' "
                       "AND $2 <> '' AND lease_until < now())) RETURNING id",
                       {P(run), P(options_.server_id),
                        P(static_cast<int64_t>(options_.lease.count()))},
                       what));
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
  std::string sql = std::string("SELECT ") + kRunColumns + " FROM runs" +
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
    Result<RunRow> row = ReadRun(r.get(), i);
    if (!row.ok()) return row.status().WithPrefix(what);
    runs.push_back(std::move(*row));
  }
  if (!runs.empty()) {
    // The tags of the page's ids only, merged in id order.
    std::vector<RunRow> by_id = std::move(runs);
    std::sort(by_id.begin(), by_id.end(),
              [](const RunRow& a, const RunRow& b) { return a.id < b.id; });
    CDKF_ASSIGN_OR_RETURN(
        PgResult tags,
        Exec(conn_.get(),
             "SELECT run_id, key, value FROM run_tags WHERE run_id BETWEEN $1 AND $2 ORDER BY "
             "run_id, key",
             {P(by_id.front().id), P(by_id.back().id)}, what + ": tags"));
    ReadTags(tags.get(), &by_id);
    if (filter.descending) std::reverse(by_id.begin(), by_id.end());
    runs = std::move(by_id);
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
      Exec(conn_.get(), std::string("SELECT ") + kRunColumns + " FROM runs WHERE id = $1", {P(run)},
           what));
  if (PQntuples(r.get()) == 0) {
    return Status::NotFound(what + ": no run with id " + std::to_string(run));
  }
  Result<RunRow> row = ReadRun(r.get(), 0);
  if (!row.ok()) return row.status().WithPrefix(what);
  std::vector<RunRow> one{std::move(*row)};
  CDKF_ASSIGN_OR_RETURN(PgResult tags,
                        Exec(conn_.get(),
                             "SELECT run_id, key, value FROM run_tags WHERE run_id = $1 ORDER "
                             "BY key",
                             {P(run)}, what + ": tags"));
  ReadTags(tags.get(), &one);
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
           "SELECT frame, track_id, x, y, z, l, w, h, yaw, score, coalesce(type, 2) FROM tracks "
           "WHERE run_id = $1 "
           "AND sequence = $2 AND ($3::integer IS NULL OR frame = $3) ORDER BY frame, ordinal, "
           "track_id",
           {P(run), P(sequence), frame ? P(static_cast<int64_t>(*frame)) : Param{}}, what));
  std::vector<TrackRow> out;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    TrackRow t;
    t.sequence = sequence;
    t.frame = static_cast<int>(Int(r.get(), i, 0));
    t.track_id = static_cast<int>(Int(r.get(), i, 1));
    t.box.x = Real(r.get(), i, 2);
    t.box.y = Real(r.get(), i, 3);
    t.box.z = Real(r.get(), i, 4);
    t.box.l = Real(r.get(), i, 5);
    t.box.w = Real(r.get(), i, 6);
    t.box.h = Real(r.get(), i, 7);
    t.box.yaw = Real(r.get(), i, 8);
    t.score = Real(r.get(), i, 9);
    t.type = static_cast<int>(Int(r.get(), i, 10));
    out.push_back(t);
  }
  return out;
}

Result<std::vector<FrameRow>> PostgresRunStore::GetFrames(int64_t run,
                                                          const std::string& sequence) {
  const std::string what = "get frames of " + RunName(run);
  CDKF_RETURN_IF_ERROR(CheckRunExists(conn_.get(), run, what));
  CDKF_ASSIGN_OR_RETURN(
      PgResult r, Exec(conn_.get(),
                       "SELECT frame, detections, fused, tracks, tp, fp, fn, ids, processing_ms "
                       "FROM frames WHERE run_id = $1 AND sequence = $2 ORDER BY frame",
                       {P(run), P(sequence)}, what));
  std::vector<FrameRow> out;
  for (int i = 0; i < PQntuples(r.get()); ++i) {
    FrameRow f;
    f.sequence = sequence;
    f.frame = static_cast<int>(Int(r.get(), i, 0));
    f.detections = static_cast<int>(Int(r.get(), i, 1));
    f.fused = static_cast<int>(Int(r.get(), i, 2));
    f.tracks = static_cast<int>(Int(r.get(), i, 3));
    f.tp = CountOf(r.get(), i, 4);
    f.fp = CountOf(r.get(), i, 5);
    f.fn = CountOf(r.get(), i, 6);
    f.ids = CountOf(r.get(), i, 7);
    f.processing_ms = Real(r.get(), i, 8);
    out.push_back(std::move(f));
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
  CDKF_ASSIGN_OR_RETURN(
      PgResult r, Exec(conn_.get(),
                       "UPDATE runs SET status = 'interrupted' WHERE status = 'running' AND "
                       "lease_until < now()",
                       {}, "mark runs whose lease ran out as interrupted"));
  return static_cast<int64_t>(std::strtoll(PQcmdTuples(r.get()), nullptr, 10));
}

}  // namespace cdkf::storage
