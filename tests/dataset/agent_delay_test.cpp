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

// The scores of one agent's boxes, frame by frame: what tells the frames above apart.
std::vector<std::vector<double>> Scores(const std::vector<std::vector<tracker::Detection>>& f) {
  std::vector<std::vector<double>> out;
  for (const auto& boxes : f) {
    out.emplace_back();
    for (const tracker::Detection& d : boxes) out.back().push_back(d.score);
  }
  return out;
}

// One sequence of the three agents, agent 1 the frames above, the others one box a frame.
tracker::AgentFrames Sequence(int n) {
  tracker::AgentFrames a(3, std::vector<std::vector<tracker::Detection>>(n));
  a[1] = Frames(n);
  for (int i = 0; i < n; ++i) {
    a[0][i].resize(1);
    a[2][i].resize(1);
  }
  return a;
}

TEST(AgentDelayTest, FrameTGetsTheBoxesOfFrameTMinusKAndTheirAge) {
  const tracker::AgentFrames original = Sequence(7);
  tracker::AgentFrames delayed = original;
  tracker::AgentAges ages;
  ApplyAgentDelays({{"1", 2}}, kAgents, 0.1, 1, "0000", &delayed, &ages);
  ASSERT_EQ(delayed[1].size(), original[1].size());
  ASSERT_EQ(ages.size(), 3u);
  EXPECT_TRUE(ages[0].empty() && ages[2].empty());  // in time
  EXPECT_TRUE(delayed[1][0].empty() && delayed[1][1].empty());
  for (size_t t = 2; t < delayed[1].size(); ++t) {
    ASSERT_EQ(delayed[1][t].size(), original[1][t - 2].size()) << t;
    for (const tracker::Detection& d : delayed[1][t]) EXPECT_EQ(d.score, t - 2.0);
    EXPECT_DOUBLE_EQ(ages[1][t], 0.2) << t;
  }
  EXPECT_EQ(Scores(delayed[0]), Scores(original[0]));
  EXPECT_EQ(Scores(delayed[2]), Scores(original[2]));
  tracker::AgentFrames all_late = original;
  ApplyAgentDelays({{"1", 9}}, kAgents, 0.1, 1, "0000", &all_late, &ages);
  for (const auto& f : all_late[1]) EXPECT_TRUE(f.empty());
  tracker::AgentFrames in_time = original;
  ApplyAgentDelays({{"1", 0}}, kAgents, 0.1, 1, "0000", &in_time, &ages);
  EXPECT_EQ(Scores(in_time[1]), Scores(original[1]));
  for (double age : ages[1]) EXPECT_EQ(age, 0.0);
}

std::string LatencyErrorOf(const std::vector<std::string>& specs) {
  Result<std::vector<AgentDelay>> r = ParseAgentLatencies(specs, kAgents, "--agent-latency");
  return r.ok() ? "" : r.status().message();
}

TEST(AgentDelayTest, ParsesLatenciesWithAndWithoutJitter) {
  Result<std::vector<AgentDelay>> r =
      ParseAgentLatencies({"1=150:50", "2=80.5"}, kAgents, "--agent-latency");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_TRUE((*r)[0].random);
  EXPECT_EQ((*r)[0].mean_ms, 150);
  EXPECT_EQ((*r)[0].jitter_ms, 50);
  EXPECT_EQ((*r)[1].mean_ms, 80.5);
  EXPECT_EQ((*r)[1].jitter_ms, 0);
  EXPECT_NE(LatencyErrorOf({"1"}).find("--agent-latency '1': expected NAME=MEAN_MS[:JITTER_MS]"),
            std::string::npos);
  EXPECT_NE(LatencyErrorOf({"ego=100"}).find("is the ego"), std::string::npos);
  for (const char* bad : {"1=-5", "1=abc", "1=", "1=20000", "1=nan", "1=inf"}) {
    EXPECT_NE(LatencyErrorOf({bad}).find("the mean latency"), std::string::npos) << bad;
  }
  for (const char* bad : {"1=100:-1", "1=100:", "1=100:x", "1=100:1:2"}) {
    EXPECT_NE(LatencyErrorOf({bad}).find("the jitter"), std::string::npos) << bad;
  }
  Result<std::vector<AgentDelay>> both = ParseAgentLinks({"1=2"}, {"1=100"}, kAgents);
  ASSERT_FALSE(both.ok());
  EXPECT_NE(both.status().message().find("agent '1' has both --agent-delay and --agent-latency"),
            std::string::npos);
  Result<std::vector<AgentDelay>> links = ParseAgentLinks({"1=2"}, {"2=100:10"}, kAgents);
  ASSERT_TRUE(links.ok()) << links.status().ToString();
  EXPECT_EQ(links->size(), 2u);
}

TEST(AgentDelayTest, ALatencyWithoutJitterIsTheFixedDelay) {
  AgentDelay random{"1", 0, true, 200, 0};
  AgentDelay fixed{"1", 2};
  EXPECT_EQ(DeliveredCaptures(random, 50, 0.1, 7, "0003"),
            DeliveredCaptures(fixed, 50, 0.1, 7, "0003"));
  // 150 ms at 10 Hz: a capture arrives between two frames and is taken at the next one.
  random.mean_ms = 150;
  const std::vector<int> c = DeliveredCaptures(random, 10, 0.1, 7, "0003");
  EXPECT_EQ(c[0], -1);
  EXPECT_EQ(c[1], -1);
  for (int f = 2; f < 10; ++f) EXPECT_EQ(c[f], f - 2) << f;
}

TEST(AgentDelayTest, AJitteredLinkIsRepeatableNewestFirstAndDrawsPerSequence) {
  const AgentDelay link{"1", 0, true, 150, 80};
  const std::vector<int> a = DeliveredCaptures(link, 400, 0.1, 1, "0000");
  EXPECT_EQ(a, DeliveredCaptures(link, 400, 0.1, 1, "0000"));
  EXPECT_NE(a, DeliveredCaptures(link, 400, 0.1, 2, "0000"));
  EXPECT_NE(a, DeliveredCaptures(link, 400, 0.1, 1, "0001"));
  int repeated = 0, skipped = 0;
  double age = 0;
  int aged = 0;
  for (size_t f = 1; f < a.size(); ++f) {
    EXPECT_LE(a[f], static_cast<int>(f));
    EXPECT_GE(a[f], a[f - 1]) << f;  // never an older capture than the last frame's
    if (a[f] >= 0 && a[f] == a[f - 1]) ++repeated;
    if (a[f - 1] >= 0 && a[f] > a[f - 1] + 1) ++skipped;
    if (a[f] >= 0) {
      age += static_cast<double>(static_cast<int>(f) - a[f]);
      ++aged;
    }
  }
  // The jitter makes some frames see no new capture and others skip one; the mean age of what
  // arrives lies between the mean latency and one frame more.
  EXPECT_GT(repeated, 10);
  EXPECT_GT(skipped, 10);
  EXPECT_GT(age / aged, 1.5);
  EXPECT_LT(age / aged, 3.0);
}

}  // namespace
}  // namespace cdkf::dataset
