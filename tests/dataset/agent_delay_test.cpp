#include "cdkf/dataset/agent_delay.h"

#include <gtest/gtest.h>

namespace cdkf::dataset {
namespace {

const std::vector<std::string> kAgents = {"ego", "1", "2"};

std::string ErrorOf(const std::vector<std::string>& specs) {
  Result<std::vector<AgentDelay>> r = ParseAgentDelays(specs, kAgents, "--agent-delay");
  return r.ok() ? "" : r.status().message();
}

TEST(AgentDelayTest, ParsesDelaysOfTheOtherAgents) {
  Result<std::vector<AgentDelay>> r = ParseAgentDelays({"1=2", "2=0"}, kAgents, "--agent-delay");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_EQ((*r)[0].agent, "1");
  EXPECT_EQ((*r)[0].frames, 2);
  EXPECT_EQ((*r)[1].frames, 0);
}

TEST(AgentDelayTest, RefusesWhatIsNoDelayOfAnAgentNamingTheSpec) {
  EXPECT_NE(ErrorOf({"12"}).find("--agent-delay '12': expected NAME=FRAMES"), std::string::npos);
  EXPECT_NE(ErrorOf({"3=1"}).find("'3' is not one of the agents"), std::string::npos);
  EXPECT_NE(ErrorOf({"ego=1"}).find("is the ego"), std::string::npos);
  for (const char* bad : {"1=-1", "1=1.5", "1=", "1=x", "1=101"}) {
    EXPECT_NE(ErrorOf({bad}).find("whole number of frames in [0, 100]"), std::string::npos) << bad;
  }
  EXPECT_NE(ErrorOf({"1=1", "1=2"}).find("given twice"), std::string::npos);
}

std::vector<std::vector<tracker::Detection>> Frames(int n) {
  std::vector<std::vector<tracker::Detection>> f(n);
  for (int i = 0; i < n; ++i) {
    f[i].resize(i % 3);  // frame i holds i % 3 boxes, scored i
    for (tracker::Detection& d : f[i]) d.score = i;
  }
  return f;
}

TEST(AgentDelayTest, FrameTGetsTheBoxesOfFrameTMinusK) {
  const auto original = Frames(7);
  auto delayed = original;
  DelayFrames(2, &delayed);
  ASSERT_EQ(delayed.size(), original.size());
  EXPECT_TRUE(delayed[0].empty() && delayed[1].empty());
  for (size_t t = 2; t < delayed.size(); ++t) {
    ASSERT_EQ(delayed[t].size(), original[t - 2].size()) << t;
    for (const tracker::Detection& d : delayed[t]) EXPECT_EQ(d.score, t - 2.0);
  }
  auto all_late = original;
  DelayFrames(9, &all_late);
  for (const auto& f : all_late) EXPECT_TRUE(f.empty());
  auto in_time = original;
  DelayFrames(0, &in_time);
  EXPECT_EQ(in_time.size(), original.size());
  for (size_t t = 0; t < in_time.size(); ++t) EXPECT_EQ(in_time[t].size(), original[t].size());
}

}  // namespace
}  // namespace cdkf::dataset
