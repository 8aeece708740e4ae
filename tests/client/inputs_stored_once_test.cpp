// Inputs stored once (issue 30 item 5), through the real cdkf-server and cdkf on both stores
// (SQLite in a temp dir; PostgreSQL on a private server, skipped with a message when the
// `postgresql` package is not installed): a second run of the same data stores no input part
// again, a run of the ego alone shares the ego's detections and the labels, `cdkf delete` of a
// run leaves the others whole (their exports unchanged) and the last delete removes every part;
// a run's export is byte for byte what `cdkf track` writes of the same data.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cdkf/storage/sqlite_run_store.h"
#include "server_process.h"
#include "storage/postgres_instance.h"
#include "test_env.h"
#ifdef CDKF_HAVE_POSTGRES
#include "cdkf/storage/postgres_run_store.h"
#endif

namespace cdkf::client {
namespace {

using nlohmann::json;

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every result file of `dir`, by name.
std::map<std::string, std::string> Files(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    out[e.path().filename().string()] = ReadAll(e.path().string());
  return out;
}

class InputsStoredOnceTest : public ::testing::TestWithParam<std::string> {};

TEST_P(InputsStoredOnceTest, ASecondRunStoresNoInputAgainAndTheLastDeleteRemovesIt) {
  testing::TempDir tmp;
  std::vector<std::string> extra;
  std::string pg_uri;
  if (GetParam() == "postgresql") {
#ifdef CDKF_HAVE_POSTGRES
    std::string why;
    testing::PostgresInstance* pg = testing::PostgresInstance::Get(&why);
    if (pg == nullptr) GTEST_SKIP() << why << ": PostgreSQL server test skipped";
    pg_uri = pg->NewDatabase(&why);
    ASSERT_FALSE(pg_uri.empty()) << why;
    extra = {"--store", pg_uri};
#else
    GTEST_SKIP() << "built without libpq (apt-get install libpq-dev): PostgreSQL test skipped";
#endif
  }
  const std::string db = tmp.File("cdkf.sqlite");
  const std::string partition = "cdkf-once-" + GetParam() + "-" + std::to_string(::getpid());
  testing::ServerProcess server(db, partition, extra, tmp.File("server.log"));
  // The store's count of input parts, read beside the server (a --db reader; a second
  // PostgreSQL connection).
  auto stats = [&]() -> storage::InputStats {
    if (GetParam() == "sqlite") {
      storage::OpenOptions o;
      o.read_only = true;
      Result<storage::SqliteRunStore> s = storage::SqliteRunStore::Open(db, o);
      EXPECT_TRUE(s.ok()) << s.status().ToString();
      return s.ok() ? *s->GetInputStats() : storage::InputStats{};
    }
#ifdef CDKF_HAVE_POSTGRES
    Result<storage::PostgresRunStore> s = storage::PostgresRunStore::Open(pg_uri);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return s.ok() ? *s->GetInputStats() : storage::InputStats{};
#else
    return {};
#endif
  };

  const std::string s = CDKF_SAMPLE_DIR;
  const std::string p =
      " --partition " + partition + " --timeout 20000 --credentials " + tmp.File("cred");
  const std::string labels = " --labels " + s + "/label --seqmap " + s + "/seqmap.txt";
  const std::string both = " --det ego=" + s + "/detection/ego --det 1=" + s + "/detection/1";
  std::string out;
  ASSERT_EQ(testing::RunBinary("submit" + both + labels + " --name first --json" + p, &out), 0)
      << out;
  const storage::InputStats once = stats();
  EXPECT_GT(once.parts, 0);
  // The same data again, in batches of another size.
  ASSERT_EQ(testing::RunBinary("submit" + both + labels + " --name second --batch 7" + p, &out), 0)
      << out;
  const storage::InputStats twice = stats();
  EXPECT_EQ(twice.parts, once.parts);
  EXPECT_EQ(twice.bytes, once.bytes);
  EXPECT_EQ(twice.references, 2 * once.references);
  // The ego alone: its detections and the labels are stored already.
  ASSERT_EQ(testing::RunBinary("submit --det ego=" + s + "/detection/ego" + labels +
                                   " --preset ab3dmot --name ego" + p,
                               &out),
            0)
      << out;
  EXPECT_EQ(stats().parts, once.parts);

  // The export of the stored run is what cdkf track writes of the same data.
  ASSERT_EQ(testing::RunBinary("export 2 --out " + tmp.File("export2") + p, &out), 0) << out;
  ASSERT_EQ(testing::RunBinary("track" + both + " --seqmap " + s +
                                   "/seqmap.txt --preset cdkf --out " + tmp.File("track"),
                               &out),
            0)
      << out;
  const auto tracked = Files(tmp.File("track"));
  EXPECT_EQ(Files(tmp.File("export2")), tracked);

  // Deleting runs: the others stay whole, and the last one takes the parts with it.
  ASSERT_EQ(testing::RunBinary("delete 1" + p, &out), 0) << out;
  EXPECT_EQ(stats().parts, once.parts);
  ASSERT_EQ(testing::RunBinary("export 2 --out " + tmp.File("export2-again") + p, &out), 0) << out;
  EXPECT_EQ(Files(tmp.File("export2-again")), tracked);
  ASSERT_EQ(testing::RunBinary("delete 2" + p, &out), 0) << out;
  const storage::InputStats ego_only = stats();
  EXPECT_GT(ego_only.parts, 0);
  EXPECT_LT(ego_only.parts, once.parts);  // vehicle 1's detections went with the last run on them
  ASSERT_EQ(testing::RunBinary("delete 3" + p, &out), 0) << out;
  const storage::InputStats none = stats();
  EXPECT_EQ(none.parts, 0);
  EXPECT_EQ(none.bytes, 0);
  EXPECT_EQ(server.Stop(), 0);
}

INSTANTIATE_TEST_SUITE_P(Stores, InputsStoredOnceTest, ::testing::Values("sqlite", "postgresql"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
}  // namespace cdkf::client
