// cdkf sweep against the real cdkf-server: one run per configuration of the grid, each equal to
// the same configuration submitted alone; a grid key the configuration does not have is refused
// before anything is sent.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

// `cdkf ARGS` with its stdout only (the sweep reports each run on stderr) in *out.
int Stdout(const std::string& args, std::string* out) {
  return support::Shell(testing::BinPath("cdkf") + " " + args + " 2>/dev/null", out);
}

std::string DataArgs() {
  const std::string s = CDKF_SAMPLE_DIR;
  return " --det ego=" + s + "/detection/ego --det 1=" + s + "/detection/1 --labels " + s +
         "/label --seqmap " + s + "/seqmap.txt";
}

TEST(SweepCliTest, EveryConfigurationOfTheGridIsTheRunOfThatConfiguration) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-sweep-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  const std::string grid = tmp.File("grid.json");
  std::ofstream(grid) << R"({"preset": "ab3dmot", "grid": {"tracker.min_hits": [1, 3]}})";
  std::string out;
  ASSERT_EQ(Stdout("sweep --config-grid " + grid + DataArgs() +
                       " --name sweep --json --timeout 20000 --partition " + partition,
                   &out),
            0)
      << out;
  const json rows = json::parse(out)["runs"];
  ASSERT_EQ(rows.size(), 2u) << out;
  std::set<int> seen;
  for (const json& row : rows) {
    ASSERT_TRUE(row["error"].is_null()) << row.dump();
    const int min_hits = row["params"]["tracker.min_hits"].get<int>();
    seen.insert(min_hits);
    // The same configuration, submitted alone.
    const std::string config = tmp.File("min_hits_" + std::to_string(min_hits) + ".json");
    std::ofstream(config) << R"({"preset": "ab3dmot", "tracker": {"min_hits": )" << min_hits
                          << "}}";
    std::string alone;
    ASSERT_EQ(Stdout("submit --config " + config + DataArgs() +
                         " --name alone --json --timeout 20000 --partition " + partition,
                     &alone),
              0)
        << alone;
    EXPECT_EQ(row["evaluation"]["overall"], json::parse(alone)["evaluation"]["overall"])
        << "min_hits " << min_hits;
  }
  EXPECT_EQ(seen, (std::set<int>{1, 3}));
  // Sorted best first.
  EXPECT_GE(rows[0]["evaluation"]["overall"]["3d"]["samota"].get<double>(),
            rows[1]["evaluation"]["overall"]["3d"]["samota"].get<double>());
  // The table names each configuration.
  ASSERT_EQ(Stdout("sweep --config-grid " + grid + DataArgs() +
                       " --name table --timeout 20000 --partition " + partition,
                   &out),
            0);
  EXPECT_NE(out.find("tracker.min_hits=3"), std::string::npos) << out;
  EXPECT_NE(out.find("sAMOTA"), std::string::npos) << out;
  EXPECT_EQ(server.Stop(), 0);
}

// Issue 30: a sweep's runs were orphans (no tag, note, preset or client version; the client that
// ran the sweep could not tag or delete them). Now they are one group this client owns.
TEST(SweepCliTest, ASweepsRunsAreAGroupItsClientOwns) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-sweep-group-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  const std::string grid = tmp.File("grid.json");
  std::ofstream(grid) << R"({"preset": "ab3dmot", "grid": {"tracker.min_hits": [1, 3]}})";
  const std::string p =
      " --timeout 20000 --partition " + partition + " --credentials " + tmp.File("credentials");
  std::string out;
  ASSERT_EQ(Stdout("sweep --config-grid " + grid + DataArgs() +
                       " --name minhits --tag study=hits --note 'two values' --json" + p,
                   &out),
            0)
      << out;
  const json sweep = json::parse(out);
  const std::string id = sweep["sweep"]["id"].get<std::string>();
  EXPECT_EQ(sweep["sweep"]["name"], "minhits");
  ASSERT_EQ(id.size(), 16u) << out;
  // A second sweep of the same name is another group.
  ASSERT_EQ(Stdout("sweep --config-grid " + grid + DataArgs() + " --name minhits --json" + p, &out),
            0);
  EXPECT_NE(json::parse(out)["sweep"]["id"], id);

  ASSERT_EQ(Stdout("runs --json --tag sweep.id=" + id + p, &out), 0) << out;
  const json runs = json::parse(out)["runs"];
  ASSERT_EQ(runs.size(), 2u) << out;
  ASSERT_EQ(Stdout("runs --json --tag sweep=minhits" + p, &out), 0) << out;
  EXPECT_EQ(json::parse(out)["runs"].size(), 4u) << out;
  // runs --group lists the group; compare --group ranks it, the best first.
  ASSERT_EQ(Stdout("runs --json --group " + id + p, &out), 0) << out;
  EXPECT_EQ(json::parse(out)["runs"], runs);
  ASSERT_EQ(Stdout("compare --group " + id + " --json" + p, &out), 0) << out;
  const json ranked = json::parse(out);
  ASSERT_EQ(ranked["runs"].size(), 2u) << out;
  EXPECT_GE(ranked["runs"][0]["evaluation"]["overall"]["3d"]["samota"].get<double>(),
            ranked["runs"][1]["evaluation"]["overall"]["3d"]["samota"].get<double>());
  ASSERT_EQ(Stdout("compare --group " + id + p, &out), 0) << out;
  EXPECT_NE(out.find("group " + id + ": 2 runs ranked by samota, each against the best"),
            std::string::npos)
      << out;
  EXPECT_EQ(Stdout("compare --group 0000000000000000" + p, &out), 2) << out;
  EXPECT_EQ(Stdout("compare 1 2 --group " + id + p, &out), 2) << out;
  for (const json& r : runs) {
    const std::string run = std::to_string(r["id"].get<int64_t>());
    std::string shown;
    ASSERT_EQ(Stdout("show " + run + " --json" + p, &shown), 0) << shown;
    const json s = json::parse(shown)["run"];
    EXPECT_EQ(s["preset"], "config:grid.json") << shown;
    EXPECT_EQ(s["tags"]["study"], "hits") << shown;
    EXPECT_EQ(s["tags"]["sweep"], "minhits") << shown;
    EXPECT_EQ(s["tags"]["sweep.base"], "ab3dmot") << shown;
    EXPECT_NE(s["tags"]["sweep.point"].get<std::string>().find("tracker.min_hits="),
              std::string::npos)
        << shown;
    EXPECT_EQ(s["note"], "two values") << shown;
    EXPECT_NE(s["client_version"], "") << shown;
    // This user (another process, with the kept credential) tags and deletes the runs.
    std::string changed;
    EXPECT_EQ(Stdout("tag " + run + " reviewed=yes" + p, &changed), 0) << changed;
    EXPECT_EQ(Stdout("delete " + run + p, &changed), 0) << changed;
  }
  ASSERT_EQ(Stdout("runs --json --tag sweep.id=" + id + p, &out), 0) << out;
  EXPECT_EQ(json::parse(out)["runs"].size(), 0u) << out;
  // The group's tags are the sweep's own.
  EXPECT_EQ(
      Stdout("sweep --config-grid " + grid + DataArgs() + " --name x --tag sweep=mine" + p, &out),
      2);
  EXPECT_EQ(server.Stop(), 0);
}

TEST(SweepCliTest, AGridTheConfigurationDoesNotHaveIsRefusedBeforeAnythingIsSent) {
  testing::TempDir tmp;
  const std::string grid = tmp.File("grid.json");
  std::ofstream(grid) << R"({"preset": "cdkf", "grid": {"tracker.no_such_key": [1]}})";
  std::string out;
  // No server runs: a refusal after connecting would say "no cdkf-server answered".
  EXPECT_EQ(testing::RunBinary("sweep --config-grid " + grid + DataArgs() +
                                   " --name x --timeout 300 --partition cdkf-sweep-none",
                               &out),
            2);
  EXPECT_NE(out.find("tracker.no_such_key: unknown key"), std::string::npos) << out;
  std::ofstream(grid) << R"({"preset": "cdkf", "grid": {"tracker.min_hits": []}})";
  EXPECT_EQ(testing::RunBinary("sweep --config-grid " + grid + DataArgs() +
                                   " --name x --timeout 300 --partition cdkf-sweep-none",
                               &out),
            2);
  EXPECT_NE(out.find("grid.tracker.min_hits: must be a non-empty list"), std::string::npos) << out;
}

}  // namespace
}  // namespace cdkf::client
