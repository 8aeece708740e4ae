// cdkf-server on PostgreSQL (--store postgresql://...): a private PostgreSQL server
// (tests/storage/postgres_instance.h; skipped with a message when the `postgresql` package is not
// installed), the real cdkf-server and cdkf. A run stored in PostgreSQL has the same evaluation
// and tracks as the same run on SQLite, and a second server on the same database refuses to start
// naming the first.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "server_process.h"
#include "storage/postgres_instance.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

std::string SubmitArgs(const std::string& partition, const std::string& name) {
  const std::string s = CDKF_SAMPLE_DIR;
  return "submit --det ego=" + s + "/detection/ego --det 1=" + s + "/detection/1 --labels " + s +
         "/label --seqmap " + s + "/seqmap.txt --preset cdkf --name " + name +
         " --json --timeout 20000 --partition " + partition;
}

// Submits the sample and returns the run's summary and the tracks of sequence 0000 (as JSON).
json SubmitAndRead(const std::string& partition) {
  std::string out;
  EXPECT_EQ(testing::RunBinary(SubmitArgs(partition, "same-run") + " 2>/dev/null", &out), 0) << out;
  const json submitted = json::parse(out, nullptr, false);
  if (!submitted.is_object() || !submitted.contains("run")) return json();
  const std::string run = std::to_string(submitted["run"]["id"].get<int64_t>());
  std::string summary, tracks;
  EXPECT_EQ(testing::RunBinary("summary " + run + " --json --partition " + partition, &summary), 0)
      << summary;
  EXPECT_EQ(testing::RunBinary("tracks " + run + " --sequence 0000 --json --partition " + partition,
                               &tracks),
            0)
      << tracks;
  json s = json::parse(summary, nullptr, false);
  return {{"evaluation", s.is_object() ? s["evaluation"] : json()},
          {"frames", s.is_object() ? s["run"]["frames"] : json()},
          {"tracks", json::parse(tracks, nullptr, false)}};
}

TEST(PostgresServerTest, ARunOnPostgresEqualsTheSameRunOnSqliteAndTheDatabaseHasOneServer) {
#ifndef CDKF_HAVE_POSTGRES
  GTEST_SKIP() << "built without libpq (apt-get install libpq-dev): PostgreSQL server test skipped";
#else
  std::string why;
  testing::PostgresInstance* pg = testing::PostgresInstance::Get(&why);
  if (pg == nullptr) GTEST_SKIP() << why << ": PostgreSQL server test skipped";
  const std::string uri = pg->NewDatabase(&why);
  ASSERT_FALSE(uri.empty()) << why;
  testing::TempDir tmp;
  const std::string pid = std::to_string(::getpid());
  const std::string on_pg = "cdkf-pg-" + pid, on_sqlite = "cdkf-pg-sqlite-" + pid;
  testing::ServerProcess server(tmp.File("unused.sqlite"), on_pg, {"--store", uri},
                                tmp.File("pg-server.log"));
  testing::ServerProcess reference(tmp.File("cdkf.sqlite"), on_sqlite);
  const json stored = SubmitAndRead(on_pg);
  const json expected = SubmitAndRead(on_sqlite);
  ASSERT_TRUE(stored.is_object() && !stored["evaluation"].is_null()) << stored.dump();
  EXPECT_EQ(stored["frames"], 120);
  EXPECT_EQ(stored["evaluation"], expected["evaluation"]);
  EXPECT_EQ(stored["tracks"], expected["tracks"]);

  std::string out;
  const int code = support::Shell(
      testing::BinPath("cdkf-server") + " --store '" + uri + "' --partition " + on_pg + "-2 2>&1",
      &out);
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("the PostgreSQL database is in use by another cdkf-server (cdkf-server "),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("pid " + std::to_string(server.pid())), std::string::npos) << out;
  EXPECT_EQ(server.Stop(), 0);
  EXPECT_EQ(reference.Stop(), 0);
#endif
}

}  // namespace
}  // namespace cdkf::client
