// The fingerprints of what a run received (issue 30: a run did not say what it ran on): the same
// frames give the same digests, a change of a detection changes that agent's digest and the
// whole input's and nothing else, a change of a label only the labels', another frame range only
// the sequences'; the digests are of values, so they do not depend on where the data came from.
#include "cdkf/server/input_fingerprint.h"

#include <gtest/gtest.h>

#include <vector>

namespace cdkf::server {
namespace {

FrameInput Frame(const std::string& sequence, int frame, double shift = 0.0) {
  FrameInput f;
  f.sequence = sequence;
  f.frame = frame;
  f.timestamp = 0.1 * frame;
  for (int a = 0; a < 2; ++a) {
    tracker::AgentFrame agent;
    agent.ego_T_agent = {a * 5.0, -a * 2.0, a * 0.1};
    tracker::Detection d;
    d.box = Box3D{10.0 + frame + shift * (a == 1), -1, 5, 4, 1.8, 1.5, 0.2};
    d.score = 0.9;
    d.type = 2;
    agent.detections.push_back(d);
    f.agents.push_back(agent);
  }
  f.has_ground_truth = true;
  eval::TrackingObject g;
  g.frame = frame;
  g.track_id = 7;
  g.type = "car";
  g.box = Box3D{10.0 + frame, -1, 5, 4, 1.8, 1.5, 0.2};
  f.ground_truth.push_back(g);
  return f;
}

nlohmann::json Of(const std::vector<FrameInput>& frames) {
  InputFingerprint fp;
  for (const FrameInput& f : frames) fp.Add(f);
  return fp.Document();
}

TEST(InputFingerprintTest, TheSameFramesGiveTheSameDigestsAndCounts) {
  const nlohmann::json a = Of({Frame("0000", 0), Frame("0000", 1), Frame("0001", 5)});
  EXPECT_EQ(a, Of({Frame("0000", 0), Frame("0000", 1), Frame("0001", 5)}));
  EXPECT_EQ(a["frames"], 3);
  EXPECT_EQ(a["boxes"], 6);
  ASSERT_EQ(a["agents"].size(), 2u);
  EXPECT_EQ(a["agents"][1]["frames"], 3);
  EXPECT_EQ(a["agents"][1]["boxes"], 3);
  EXPECT_EQ(a["labels"]["frames"], 3);
  EXPECT_EQ(a["labels"]["boxes"], 3);
  EXPECT_EQ(a["sequences"]["list"],
            nlohmann::json::parse(R"([{"name": "0000", "first": 0, "last": 1, "frames": 2},
                                      {"name": "0001", "first": 5, "last": 5, "frames": 1}])"));
  EXPECT_EQ(a["sha256"].get<std::string>().size(), 64u);
  // A document taken midway does not disturb the digests that follow.
  InputFingerprint fp;
  fp.Add(Frame("0000", 0));
  (void)fp.Document();
  fp.Add(Frame("0000", 1));
  fp.Add(Frame("0001", 5));
  EXPECT_EQ(fp.Document(), a);
}

TEST(InputFingerprintTest, EachChangeShowsWhereItIs) {
  const nlohmann::json a = Of({Frame("0000", 0), Frame("0000", 1)});
  // Vehicle 1's box moved by 1 mm in one frame.
  const nlohmann::json moved = Of({Frame("0000", 0), Frame("0000", 1, 0.001)});
  EXPECT_NE(moved["sha256"], a["sha256"]);
  EXPECT_EQ(moved["agents"][0]["sha256"], a["agents"][0]["sha256"]);
  EXPECT_NE(moved["agents"][1]["sha256"], a["agents"][1]["sha256"]);
  EXPECT_EQ(moved["labels"], a["labels"]);
  EXPECT_EQ(moved["sequences"], a["sequences"]);
  // Another label.
  std::vector<FrameInput> relabelled = {Frame("0000", 0), Frame("0000", 1)};
  relabelled[1].ground_truth[0].track_id = 8;
  const nlohmann::json l = Of(relabelled);
  EXPECT_EQ(l["sha256"], a["sha256"]);
  EXPECT_NE(l["labels"]["sha256"], a["labels"]["sha256"]);
  // Timestamps are not part of the input.
  std::vector<FrameInput> later = {Frame("0000", 0), Frame("0000", 1)};
  later[1].timestamp += 5;
  EXPECT_EQ(Of(later), a);
  // The ego alone: one agent, another whole input, the ego's digest unchanged.
  std::vector<FrameInput> ego = {Frame("0000", 0), Frame("0000", 1)};
  for (FrameInput& f : ego) f.agents.resize(1);
  const nlohmann::json e = Of(ego);
  EXPECT_EQ(e["agents"].size(), 1u);
  EXPECT_NE(e["sha256"], a["sha256"]);
  EXPECT_EQ(e["agents"][0]["sha256"], a["agents"][0]["sha256"]);
  // Another frame range of the same sequence.
  const nlohmann::json shifted = Of({Frame("0000", 1), Frame("0000", 2)});
  EXPECT_NE(shifted["sequences"]["sha256"], a["sequences"]["sha256"]);
}

}  // namespace
}  // namespace cdkf::server
