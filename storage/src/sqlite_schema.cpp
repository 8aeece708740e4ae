// The SQLite store's schema: see sqlite_schema.h.
#include "sqlite_schema.h"

#include <map>
#include <memory>
#include <vector>

#include "cdkf/printable.h"
#include "cdkf/storage/track_codec.h"
#include "row_mapping.h"
#include "sqlite_statement.h"
#include "sqlite_writes.h"

namespace cdkf::storage::internal {

struct Migration {
  int version;       // the NNN of NNN_name.sql; the script sets user_version to it
  const char* name;  // the file name, for errors
  const char* sql;   // the whole script
};
// Generated from schema/sql/sqlite/*.sql by storage/CMakeLists.txt, ordered by version 1, 2, ...
const std::vector<Migration>& EmbeddedMigrations();

int KnownSqliteSchemaVersion() {
  const auto& m = EmbeddedMigrations();
  return m.empty() ? 0 : m.back().version;
}

namespace {

// Migration 008's second half, in its transaction (its script renamed the old tables): every
// stored input into parts and a manifest, every track row into its batch's block, and the old
// tables dropped.
Status MoveLegacyInputsAndTracks(sqlite3* db, const std::string& what) {
  StatementCache cache;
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
      CDKF_RETURN_IF_ERROR(InsertInput(db, cache, run, batch, MigrateLegacyInput(s.Blob(2)), at));
    }
  }
  int64_t moved = 0;
  {
    CDKF_ASSIGN_OR_RETURN(
        Statement s,
        Statement::Prepare(
            db,
            std::string("SELECT t.run_id, f.batch, ") + kLegacyTrackColumns +
                " FROM legacy_tracks t JOIN frames f ON f.run_id = t.run_id AND f.sequence = "
                "t.sequence AND f.frame = t.frame ORDER BY t.run_id, f.batch, t.sequence, "
                "t.frame, t.ordinal, t.track_id",
            what));
    std::vector<TrackRow> rows;
    int64_t run = 0, batch = 0;
    auto flush = [&]() -> Status {
      if (rows.empty()) return Status::Ok();
      std::vector<const TrackRow*> pointers;
      for (const TrackRow& t : rows) pointers.push_back(&t);
      const std::string at = what + ": the tracks of batch " + std::to_string(batch) + " of run " +
                             std::to_string(run);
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
      rows.push_back(ReadLegacyTrackRow(s, 2));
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

// ApplyMigrations with PRAGMA foreign_keys off.
Status ApplyMigrationsWithoutForeignKeys(sqlite3* db, const std::string& what) {
  for (const Migration& m : EmbeddedMigrations()) {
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

}  // namespace

Result<int> UserVersion(sqlite3* db, const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(Statement stmt, Statement::Prepare(db, "PRAGMA user_version", what));
  CDKF_ASSIGN_OR_RETURN(bool row, stmt.Step(what + ": read user_version"));
  if (!row) return Status::Internal(what + ": PRAGMA user_version returned no row");
  return static_cast<int>(stmt.Int64(0));
}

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
                                   std::to_string(KnownSqliteSchemaVersion()) + ": " + why);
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

}  // namespace cdkf::storage::internal
