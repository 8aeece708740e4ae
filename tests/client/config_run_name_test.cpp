// A run submitted with --config is listed under "config:<file name>", so that runs --preset
// finds it (its preset was empty); the real binaries and server.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

TEST(ConfigRunNameTest, ARunOfAConfigFileIsListedUnderItsName) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-config-name-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  const std::string s = CDKF_SAMPLE_DIR;
  const std::string p = " --partition " + partition + " --timeout 10000";
  std::string config;
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " track --preset cdkf-paper --print-config",
                           &config),
            0);
  const std::string file = tmp.File("my-sweep.json");
  std::ofstream(file) << config;
  std::string out;
  ASSERT_EQ(testing::RunBinary("submit --det ego=" + s + "/detection/ego --seqmap " + s +
                                   "/seqmap.txt --config " + file + " --name configured" + p,
                               &out),
            0)
      << out;
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " runs --json --preset config:my-sweep.json" +
                               p + " 2>/dev/null",
                           &out),
            0);
  const nlohmann::json runs = nlohmann::json::parse(out)["runs"];
  ASSERT_EQ(runs.size(), 1u) << out;
  EXPECT_EQ(runs[0]["name"], "configured");
  EXPECT_EQ(runs[0]["preset"], "config:my-sweep.json");
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
