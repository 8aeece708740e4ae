// A database is one file, whatever name it is reached by, and a file from elsewhere is read
// only if it is a CDKF-Track database (issue 29, items 6 and 9): the lock follows symlinks, a
// file with other hard links is refused (two names gave two servers two write-ahead logs, and
// an acknowledged run was lost), and a --db file with views, triggers or tables of its own (a
// recursive view hung `cdkf runs`, a zeroblob view cost 2.6 GB) is refused before any query.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "cdkf/storage/database_lock.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "test_env.h"

namespace cdkf::storage {
namespace {

using ::cdkf::testing::TempDir;

void ExpectError(const Status& s, const std::string& expect) {
  EXPECT_FALSE(s.ok()) << "accepted; expected '" << expect << "'";
  EXPECT_NE(s.message().find(expect), std::string::npos) << s.message();
}

// A fresh database of this build's schema at `path`.
void MakeDatabase(const std::string& path) {
  Result<SqliteRunStore> s = SqliteRunStore::Open(path);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
}

void Exec(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* error = nullptr;
  EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK)
      << (error ? error : "");
  sqlite3_free(error);
  sqlite3_close(db);
}

Result<SqliteRunStore> OpenReadOnly(const std::string& path) {
  OpenOptions o;
  o.read_only = true;
  return SqliteRunStore::Open(path, o);
}

TEST(DatabaseIdentityTest, TheLockOfASymlinkIsTheLockOfItsTarget) {
  TempDir tmp;
  MakeDatabase(tmp.File("real.sqlite"));
  std::filesystem::create_symlink(tmp.File("real.sqlite"), tmp.File("link.sqlite"));
  Result<DatabaseLock> first = DatabaseLock::Acquire(tmp.File("real.sqlite"));
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  ExpectError(DatabaseLock::Acquire(tmp.File("link.sqlite")).status(),
              "is in use by another cdkf-server");
  // And the other way round: the link first.
  first = Status::Internal("released");
  Result<DatabaseLock> by_link = DatabaseLock::Acquire(tmp.File("link.sqlite"));
  ASSERT_TRUE(by_link.ok()) << by_link.status().ToString();
  EXPECT_EQ(by_link->path(), tmp.File("real.sqlite") + ".lock");
  ExpectError(DatabaseLock::Acquire(tmp.File("real.sqlite")).status(), "is in use");
  // A server's open takes the same lock.
  OpenOptions exclusive;
  exclusive.exclusive = true;
  ExpectError(SqliteRunStore::Open(tmp.File("real.sqlite"), exclusive).status(), "is in use");
}

TEST(DatabaseIdentityTest, AFileWithOtherHardLinksIsRefusedByServersAndReaders) {
  TempDir tmp;
  MakeDatabase(tmp.File("a.sqlite"));
  ASSERT_EQ(::link(tmp.File("a.sqlite").c_str(), tmp.File("b.sqlite").c_str()), 0);
  for (const char* name : {"a.sqlite", "b.sqlite"}) {
    ExpectError(DatabaseLock::Acquire(tmp.File(name)).status(), "has 2 hard links");
    ExpectError(OpenReadOnly(tmp.File(name)).status(), "has 2 hard links");
  }
  std::filesystem::remove(tmp.File("b.sqlite"));
  EXPECT_TRUE(DatabaseLock::Acquire(tmp.File("a.sqlite")).ok());
  EXPECT_TRUE(OpenReadOnly(tmp.File("a.sqlite")).ok());
}

TEST(DatabaseIdentityTest, ADanglingSymlinkIsRefusedAndANewFileIsLockedWhereItWillBe) {
  TempDir tmp;
  std::filesystem::create_symlink(tmp.File("missing.sqlite"), tmp.File("dangling.sqlite"));
  ExpectError(DatabaseLock::Acquire(tmp.File("dangling.sqlite")).status(),
              "is a symbolic link to a file that does not exist");
  std::filesystem::create_directories(tmp.File("real"));
  std::filesystem::create_directory_symlink(tmp.File("real"), tmp.File("alias"));
  Result<DatabaseLock> lock = DatabaseLock::Acquire(tmp.File("alias/new.sqlite"));
  ASSERT_TRUE(lock.ok()) << lock.status().ToString();
  EXPECT_EQ(lock->path(),
            std::filesystem::canonical(tmp.File("real")).string() + "/new.sqlite.lock");
  ExpectError(DatabaseLock::Acquire(tmp.File("real/new.sqlite")).status(), "is in use");
}

TEST(DatabaseIdentityTest, AReaderOpensAFileOfTheProjectsSchema) {
  TempDir tmp;
  MakeDatabase(tmp.File("ok.sqlite"));
  Result<SqliteRunStore> s = OpenReadOnly(tmp.File("ok.sqlite"));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_TRUE(s->ListRuns(RunFilter{}).ok());
}

TEST(DatabaseIdentityTest, AReaderRefusesAFileWithSchemaObjectsOfItsOwn) {
  const struct {
    const char* name;
    const char* sql;
    const char* expect;
  } crafted[] = {
      {"recursive view",
       "CREATE VIEW forever AS WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) "
       "SELECT x FROM c",
       "view 'forever' is not part of the schema"},
      {"zeroblob view", "CREATE VIEW big AS SELECT zeroblob(1000000000) AS b",
       "view 'big' is not part of the schema"},
      {"trigger", "CREATE TRIGGER t AFTER INSERT ON runs BEGIN SELECT 1; END",
       "trigger 't' is not part of the schema"},
      {"extra table", "CREATE TABLE mine(x)", "table 'mine' is not part of the schema"},
      {"table replaced by a view",
       "DROP TABLE run_tags; CREATE VIEW run_tags AS WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL "
       "SELECT x + 1 FROM c) SELECT x AS run_id, '' AS key, '' AS value FROM c",
       "view 'run_tags' is not part of the schema"},
      {"changed index",
       "DROP INDEX runs_by_status; CREATE INDEX runs_by_status ON runs (status, name)",
       "index 'runs_by_status' is not as the migrations made it"},
  };
  for (const auto& c : crafted) {
    SCOPED_TRACE(c.name);
    TempDir tmp;
    MakeDatabase(tmp.File("x.sqlite"));
    Exec(tmp.File("x.sqlite"), c.sql);
    const Result<SqliteRunStore> s = OpenReadOnly(tmp.File("x.sqlite"));
    ExpectError(s.status(), "not a CDKF-Track database of schema version");
    ExpectError(s.status(), c.expect);
  }
}

TEST(DatabaseIdentityTest, AReaderRefusesAFileMissingPartOfTheSchema) {
  TempDir tmp;
  MakeDatabase(tmp.File("x.sqlite"));
  Exec(tmp.File("x.sqlite"), "DROP TABLE run_tags");
  ExpectError(OpenReadOnly(tmp.File("x.sqlite")).status(), "'run_tags_by_key' is missing");
}

}  // namespace
}  // namespace cdkf::storage
