// The SQLite store's schema: the compiled-in migrations (schema/sql/sqlite/NNN_name.sql, by
// PRAGMA user_version) and the check that a file someone else made has exactly their schema.
// Internal to storage/.
#pragma once

#include <sqlite3.h>

#include <string>

#include "cdkf/status.h"

namespace cdkf::storage::internal {

// The newest migration's version: the schema version this build knows.
int KnownSqliteSchemaVersion();

// The file's PRAGMA user_version.
Result<int> UserVersion(sqlite3* db, const std::string& what);

// Applies the migrations the file lacks, each in a transaction of its own. Runs them with
// PRAGMA foreign_keys off, as SQLite's procedure for changing a table asks (a migration that
// rebuilds a table drops the old one: with foreign keys on, the drop would delete every row
// that refers to it), and checks the foreign keys (PRAGMA foreign_key_check) before each
// commit instead. The pragma cannot change inside a transaction, so it is set here, between
// them, and set back to what it was on every return.
Status ApplyMigrations(sqlite3* db, const std::string& what);

// InvalidArgument unless the schema of `db` is exactly what the migrations make: a file with a
// view, trigger or table of its own (a recursive view that never ends, a view of zeroblob(1e9))
// is not a CDKF-Track database, whatever its user_version says.
Status CheckSchemaIsOurs(sqlite3* db, const std::string& what);

}  // namespace cdkf::storage::internal
