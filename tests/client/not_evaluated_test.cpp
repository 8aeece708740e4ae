// A run submitted without labels through the real binaries and server: it completes, and every
// command says it was not evaluated instead of printing an all-zero evaluation; gate and compare
// refuse it (exit 2), a sweep marks it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

TEST(NotEvaluatedTest, ARunWithoutLabelsSaysSoEverywhere) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-not-evaluated-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  const std::string s = CDKF_SAMPLE_DIR;
  const std::string p = " --partition " + partition + " --timeout 10000";
  std::string out;
  ASSERT_EQ(testing::RunBinary("submit --det ego=" + s + "/detection/ego --seqmap " + s +
                                   "/seqmap.txt --name unlabelled" + p,
                               &out),
            0)
      << out;
  EXPECT_NE(out.find("not evaluated: no frame of the run has ground truth"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("sAMOTA"), std::string::npos) << "no metrics table: " << out;
  ASSERT_EQ(testing::RunBinary("submit --det ego=" + s + "/detection/ego --labels " + s +
                                   "/label --seqmap " + s + "/seqmap.txt --name labelled" + p,
                               &out),
            0)
      << out;

  ASSERT_EQ(testing::RunBinary("summary 1" + p, &out), 0) << out;
  EXPECT_NE(out.find("not evaluated"), std::string::npos) << out;
  ASSERT_EQ(
      support::Shell(testing::BinPath("cdkf") + " summary 1 --json" + p + " 2>/dev/null", &out), 0);
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j["evaluation"]["evaluated"], false);
  EXPECT_TRUE(j["evaluation"]["overall"].empty());

  EXPECT_EQ(testing::RunBinary("gate --run 1 --protocol 3d --require 'samota>=1'" + p, &out), 2);
  EXPECT_NE(out.find("run 1 was not evaluated"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("compare 1 2" + p, &out), 2);
  EXPECT_NE(out.find("run 1 has no metrics to compare (not evaluated"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("report 1 --out " + tmp.File("report") + p, &out), 2);
  EXPECT_NE(out.find("was not evaluated"), std::string::npos) << out;
  // The labelled run is evaluated as before.
  EXPECT_EQ(testing::RunBinary("gate --run 2 --protocol 3d --require 'samota>=1'" + p, &out), 0)
      << out;
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
