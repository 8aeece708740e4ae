// cdkf sweep against the real cdkf-server: one run per configuration of the grid, each equal to
// the same configuration submitted alone; a grid key the configuration does not have is refused
// before anything is sent.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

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
  EXPECT_NE(out.find("grid.tracker.min_hits: must be a non-empty list"), std::string::npos)
      << out;
}

}  // namespace
}  // namespace cdkf::client
