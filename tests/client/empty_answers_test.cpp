// An empty answer is an error where it hides a mistake: `cdkf tracks RUN --sequence X` of a
// sequence the run does not have, or of a frame it does not have, names what the run has; a
// frame the run has without any track is an empty answer. The real binaries and server.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

TEST(EmptyAnswersTest, TracksOfASequenceOrFrameTheRunLacksNameWhatItHas) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-empty-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  const std::string s = CDKF_SAMPLE_DIR;
  const std::string p = " --partition " + partition + " --timeout 10000";
  std::string out;
  ASSERT_EQ(testing::RunBinary("submit --det ego=" + s + "/detection/ego --labels " + s +
                                   "/label --seqmap " + s + "/seqmap.txt --name sample" + p,
                               &out),
            0)
      << out;
  EXPECT_EQ(testing::RunBinary("tracks 1 --sequence 9999" + p, &out), 4);
  EXPECT_NE(out.find("run 1 has no sequence '9999'; it has 0000, 0001, 0002"), std::string::npos)
      << out;
  EXPECT_EQ(testing::RunBinary("tracks 1 --sequence 0001 --frame 100000" + p, &out), 4);
  EXPECT_NE(out.find("run 1 sequence 0001 has no frame 100000; it has"), std::string::npos) << out;
  // A frame it has: its tracks (the first frame of a sequence may have none: an empty list).
  ASSERT_EQ(
      support::Shell(
          testing::BinPath("cdkf") + " tracks 1 --sequence 0001 --json" + p + " 2>/dev/null", &out),
      0);
  const nlohmann::json all = nlohmann::json::parse(out);
  ASSERT_FALSE(all.empty());
  const int frame = all[0]["frame"].get<int>();
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " tracks 1 --sequence 0001 --frame " +
                               std::to_string(frame) + " --json" + p + " 2>/dev/null",
                           &out),
            0);
  EXPECT_FALSE(nlohmann::json::parse(out).empty());
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
