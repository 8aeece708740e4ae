// Tests of the data-set statistics in cdkf/dataset/dataset_stats.h on tiny hand-counted data
// sets, in memory and written to disk in the V2V4Real layout, and on the real V2V4Real train
// split when CDKF_DATA is set.
#include "cdkf/dataset/dataset_stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "test_env.h"

namespace cdkf::dataset {
namespace {

namespace fs = std::filesystem;
using ::cdkf::testing::TempDir;

constexpr double kTol = 1e-12;

// A ground-truth row and a detection by their BEV centre.
struct GtSpec {
  int frame;
  int id;
  double x, z;
  std::string type = "Car";
};
struct DetSpec {
  int frame;
  double x, z, score;
};
struct SeqSpec {
  std::string name;
  int first;
  int last;
  std::vector<GtSpec> gt;
  std::map<std::string, std::vector<DetSpec>> dets;  // by agent
};

Box3D BoxAt(double x, double z) { return Box3D{x, -1.0, z, 4.0, 1.8, 1.5, 0.1}; }

StatsInput InMemory(const std::vector<std::string>& agents, const std::vector<SeqSpec>& seqs) {
  StatsInput in;
  in.agents = agents;
  for (const SeqSpec& s : seqs) {
    StatsSequence seq;
    seq.name = s.name;
    seq.first = s.first;
    seq.num_frames = s.last - s.first + 1;
    for (const GtSpec& g : s.gt) {
      eval::TrackingObject o;
      o.frame = g.frame;
      o.track_id = g.id;
      o.type = g.type == "DontCare" ? "dontcare" : "car";
      o.box = BoxAt(g.x, g.z);
      seq.ground_truth.push_back(o);
    }
    for (const std::string& a : agents) {
      std::vector<std::vector<tracker::Detection>> frames(seq.num_frames);
      auto it = s.dets.find(a);
      if (it != s.dets.end()) {
        for (const DetSpec& d : it->second) {
          tracker::Detection det;
          det.box = BoxAt(d.x, d.z);
          det.score = d.score;
          frames[d.frame - s.first].push_back(det);
        }
      }
      seq.detections.push_back(std::move(frames));
    }
    in.sequences.push_back(std::move(seq));
  }
  return in;
}

void WriteRaw(const std::string& path, const std::string& contents) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  ASSERT_TRUE(out) << path;
  out << contents;
}

// Writes the layout; an agent without an entry in a sequence's `dets` gets no file there.
void WriteLayout(const std::string& dir, const std::vector<std::string>& agents,
                 const std::vector<SeqSpec>& seqs) {
  std::string seqmap;
  char buf[256];
  for (const std::string& a : agents) fs::create_directories(dir + "/detection/" + a);
  for (const SeqSpec& s : seqs) {
    std::snprintf(buf, sizeof(buf), "%s empty %06d %06d\n", s.name.c_str(), s.first, s.last);
    seqmap += buf;
    std::string labels;
    for (const GtSpec& g : s.gt) {
      std::snprintf(buf, sizeof(buf), "%d %d %s 0 0 0 0 0 0 0 1.5 1.8 4.0 %.17g -1.0 %.17g 0.1\n",
                    g.frame, g.id, g.type.c_str(), g.x, g.z);
      labels += buf;
    }
    WriteRaw(dir + "/label/" + s.name + ".txt", labels);
    for (const auto& [agent, dets] : s.dets) {
      std::string lines;
      for (const DetSpec& d : dets) {
        std::snprintf(buf, sizeof(buf), "%d,2,0,0,0,0,%.17g,1.5,1.8,4.0,%.17g,-1.0,%.17g,0.1,0\n",
                      d.frame, d.score, d.x, d.z);
        lines += buf;
      }
      WriteRaw(dir + "/detection/" + agent + "/" + s.name + ".txt", lines);
    }
  }
  WriteRaw(dir + "/seqmap.txt", seqmap);
}

// Two sequences, two agents. Hand counts are in the tests below.
//   0000, frames 0..3: f0 gt 1 (5, 0), gt 2 (15, 0); f1 gt 1 (6, 0), gt 2 (0, 25); f2 empty;
//                      f3 gt 1 (30, 40), gt 3 (120, 0) and a DontCare row (ignored).
//   0001, frames 5..6: f5 gt 1 (3, 4); f6 empty.
std::vector<SeqSpec> TwoAgentScene() {
  SeqSpec s0{"0000", 0, 3, {}, {}};
  s0.gt = {{0, 1, 5, 0},
           {0, 2, 15, 0},
           {1, 1, 6, 0},
           {1, 2, 0, 25},
           {3, 1, 30, 40},
           {3, 3, 120, 0},
           {3, -1, 60, 0, "DontCare"}};
  s0.dets["ego"] = {
      {0, 5 + 1.9, 0, 0.9},          // 1.9 m from gt 1: a match
      {0, 15 + 2.1, 0, 0.2},         // 2.1 m from gt 2: no match
      {1, 6, 0, 0.5},                // on gt 1
      {3, 30 + 1.2, 40 + 1.5, 0.4},  // 1.92 m from gt 1
  };
  s0.dets["1"] = {
      {0, 5, 1.0, 0.8},       // 1 m from gt 1
      {1, 0, 25 - 1.9, 0.6},  // 1.9 m from gt 2
      {1, 50, -50, 0.1},      // nothing near
      {2, 10, 10, 0.35},      // frame without gt
  };
  SeqSpec s1{"0001", 5, 6, {{5, 1, 3, 4}}, {}};
  s1.dets["1"] = {{5, 3, 4, 0.7}};  // on the gt; ego has no file for 0001
  return {s0, s1};
}

void ExpectTwoAgentScene(const DatasetStats& s) {
  EXPECT_EQ(s.sequences, 2);
  EXPECT_EQ(s.frames, 6);
  EXPECT_EQ(s.agents, (std::vector<std::string>{"ego", "1"}));
  // gt per frame: 2 2 0 2 | 1 0 -> sorted 0 0 1 2 2 2.
  EXPECT_EQ(s.gt_boxes, 7);
  EXPECT_EQ(s.gt_per_frame.count, 6);
  EXPECT_NEAR(s.gt_per_frame.mean, 7.0 / 6.0, kTol);
  EXPECT_EQ(s.gt_per_frame.median, 1);  // rank ceil(3) = 3
  EXPECT_EQ(s.gt_per_frame.p90, 2);     // rank ceil(5.4) = 6
  // Trajectories (0000,1)=3 (0000,2)=2 (0000,3)=1 (0001,1)=1 -> sorted 1 1 2 3.
  EXPECT_EQ(s.trajectories, 4);
  EXPECT_NEAR(s.trajectory_length.mean, 1.75, kTol);
  EXPECT_EQ(s.trajectory_length.median, 1);
  EXPECT_EQ(s.trajectory_length.p90, 3);
  // Ranges 5 15 6 25 50 120 5 -> sorted 5 5 6 15 25 50 120.
  EXPECT_NEAR(s.gt_range.mean, 226.0 / 7.0, 1e-9);
  EXPECT_NEAR(s.gt_range.median, 15, 1e-9);  // rank 4
  EXPECT_NEAR(s.gt_range.p90, 120, 1e-9);    // rank ceil(6.3) = 7
  EXPECT_NEAR(s.gt_range.max, 120, 1e-9);
  const double expected_hist[kRangeBins] = {3, 1, 1, 0, 0, 1, 0, 0, 0, 0, 1};
  for (int k = 0; k < kRangeBins; ++k) {
    EXPECT_NEAR(s.range_histogram[k], expected_hist[k] / 7.0, kTol) << "bin " << k;
  }

  ASSERT_EQ(s.per_agent.size(), 2u);
  const AgentStats& ego = s.per_agent[0];
  EXPECT_EQ(ego.name, "ego");
  EXPECT_EQ(ego.detections, 4);
  EXPECT_NEAR(ego.detections_per_frame, 4.0 / 6.0, kTol);
  EXPECT_NEAR(ego.score.mean, 0.5, kTol);  // scores 0.2 0.4 0.5 0.9
  EXPECT_EQ(ego.score.p25, 0.2);
  EXPECT_EQ(ego.score.median, 0.4);
  EXPECT_EQ(ego.score.p75, 0.5);
  EXPECT_NEAR(ego.low_score_fraction, 0.25, kTol);
  EXPECT_NEAR(ego.precision_2m, 3.0 / 4.0, kTol);  // the 2.1 m one misses
  EXPECT_NEAR(ego.recall_2m, 3.0 / 7.0, kTol);     // f0 gt 1, f1 gt 1, f3 gt 1

  const AgentStats& one = s.per_agent[1];
  EXPECT_EQ(one.name, "1");
  EXPECT_EQ(one.detections, 5);
  EXPECT_NEAR(one.detections_per_frame, 5.0 / 6.0, kTol);
  EXPECT_NEAR(one.score.mean, 0.51, kTol);  // scores 0.1 0.35 0.6 0.7 0.8
  EXPECT_EQ(one.score.p25, 0.35);           // rank ceil(1.25) = 2
  EXPECT_EQ(one.score.median, 0.6);         // rank 3
  EXPECT_EQ(one.score.p75, 0.7);            // rank ceil(3.75) = 4
  EXPECT_NEAR(one.low_score_fraction, 0.2, kTol);
  EXPECT_NEAR(one.precision_2m, 3.0 / 5.0, kTol);
  EXPECT_NEAR(one.recall_2m, 3.0 / 7.0, kTol);  // f0 gt 1, f1 gt 2, f5 gt 1

  // Seen by: f0 gt1 both, gt2 none; f1 gt1 ego, gt2 "1"; f3 gt1 ego, gt3 none; f5 "1".
  ASSERT_EQ(s.seen_by_count.size(), 3u);
  EXPECT_NEAR(s.seen_by_none, 2.0 / 7.0, kTol);
  EXPECT_NEAR(s.seen_by_one, 4.0 / 7.0, kTol);
  EXPECT_NEAR(s.seen_by_all, 1.0 / 7.0, kTol);
  EXPECT_NEAR(s.seen_by_count[0], 2.0 / 7.0, kTol);
  EXPECT_NEAR(s.seen_by_count[1], 4.0 / 7.0, kTol);
  EXPECT_NEAR(s.seen_by_count[2], 1.0 / 7.0, kTol);
}

TEST(NearestRankTest, PercentilesOfOneToTen) {
  std::vector<double> v;
  for (int i = 1; i <= 10; ++i) v.push_back(i);
  EXPECT_EQ(NearestRankPercentile(v, 0), 1);
  EXPECT_EQ(NearestRankPercentile(v, 25), 3);  // ceil(2.5)
  EXPECT_EQ(NearestRankPercentile(v, 50), 5);  // the lower middle value
  EXPECT_EQ(NearestRankPercentile(v, 75), 8);  // ceil(7.5)
  EXPECT_EQ(NearestRankPercentile(v, 90), 9);  // exactly rank 9, no rounding up to 10
  EXPECT_EQ(NearestRankPercentile(v, 100), 10);
  EXPECT_TRUE(std::isnan(NearestRankPercentile({}, 50)));
}

TEST(NearestRankTest, SummarizeSortsAndEmptyIsNaN) {
  const Distribution d = Summarize({3, 1, 2});
  EXPECT_EQ(d.count, 3);
  EXPECT_EQ(d.mean, 2);
  EXPECT_EQ(d.min, 1);
  EXPECT_EQ(d.median, 2);
  EXPECT_EQ(d.max, 3);
  const Distribution e = Summarize({});
  EXPECT_EQ(e.count, 0);
  EXPECT_TRUE(std::isnan(e.mean));
  EXPECT_TRUE(std::isnan(e.p90));
}

TEST(DatasetStatsTest, HandCountedSceneInMemory) {
  Result<DatasetStats> s = ComputeStats(InMemory({"ego", "1"}, TwoAgentScene()));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectTwoAgentScene(*s);
}

TEST(DatasetStatsTest, HandCountedSceneFromFilesWithAMissingSequenceFile) {
  TempDir tmp;
  const std::vector<SeqSpec> scene = TwoAgentScene();
  WriteLayout(tmp.path(), {"ego", "1"}, scene);
  ASSERT_FALSE(fs::exists(tmp.File("detection/ego/0001.txt")));  // ego: no detections in 0001
  Result<DatasetStats> s = ComputeDatasetStats(tmp.path());
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ExpectTwoAgentScene(*s);
}

TEST(DatasetStatsTest, ThreeAgentsGiveTheFullVisibilityHistogram) {
  SeqSpec s{"0000", 0, 0, {{0, 1, 10, 0}, {0, 2, 20, 0}, {0, 3, 40, 0}}, {}};
  s.dets["ego"] = {{0, 10, 0, 0.9}, {0, 20, 0, 0.9}};
  s.dets["a"] = {{0, 10, 1, 0.9}, {0, 20, -1, 0.9}};
  s.dets["b"] = {{0, 11, 0, 0.9}};
  Result<DatasetStats> r = ComputeStats(InMemory({"ego", "a", "b"}, {s}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // gt 1: 3 agents, gt 2: 2 agents, gt 3: none.
  ASSERT_EQ(r->seen_by_count.size(), 4u);
  EXPECT_NEAR(r->seen_by_count[0], 1.0 / 3.0, kTol);
  EXPECT_EQ(r->seen_by_count[1], 0.0);
  EXPECT_NEAR(r->seen_by_count[2], 1.0 / 3.0, kTol);
  EXPECT_NEAR(r->seen_by_count[3], 1.0 / 3.0, kTol);
  EXPECT_NEAR(r->seen_by_none, 1.0 / 3.0, kTol);
  EXPECT_EQ(r->seen_by_one, 0.0);
  EXPECT_NEAR(r->seen_by_all, 1.0 / 3.0, kTol);
}

TEST(DatasetStatsTest, OneAgentSeenByOneEqualsSeenByAll) {
  SeqSpec s{"0000", 0, 1, {{0, 1, 10, 0}, {1, 1, 11, 0}}, {}};
  s.dets["ego"] = {{1, 11, 0, 0.5}};
  Result<DatasetStats> r = ComputeStats(InMemory({"ego"}, {s}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->seen_by_none, 0.5);
  EXPECT_EQ(r->seen_by_one, 0.5);
  EXPECT_EQ(r->seen_by_all, 0.5);
}

TEST(DatasetStatsTest, EmptyDataSetHasNaNStatisticsNotACrash) {
  Result<DatasetStats> r = ComputeStats(InMemory({"ego"}, {SeqSpec{"0000", 0, 2, {}, {}}}));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->frames, 3);
  EXPECT_EQ(r->gt_boxes, 0);
  EXPECT_EQ(r->gt_per_frame.mean, 0);
  EXPECT_TRUE(std::isnan(r->gt_range.mean));
  EXPECT_TRUE(std::isnan(r->per_agent[0].precision_2m));
  EXPECT_TRUE(std::isnan(r->seen_by_none));
}

TEST(DatasetStatsTest, ShapeErrorsNameTheSequence) {
  StatsInput in = InMemory({"ego"}, {SeqSpec{"0007", 0, 2, {{5, 1, 1, 1}}, {}}});
  Result<DatasetStats> r = ComputeStats(in);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("'0007'"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("frame 5"), std::string::npos) << r.status().message();

  in = InMemory({"ego"}, {SeqSpec{"0007", 0, 2, {}, {}}});
  in.sequences[0].detections[0].pop_back();
  r = ComputeStats(in);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("agent 'ego'"), std::string::npos) << r.status().message();
}

TEST(DatasetStatsTest, AgentsAreEgoFirstThenSortedFoldersOnly) {
  TempDir tmp;
  for (const char* a : {"b", "ego", "2", "10"}) fs::create_directories(tmp.File("det") + "/" + a);
  WriteRaw(tmp.File("det/notes.txt"), "not an agent\n");
  Result<std::vector<std::string>> agents = ListAgents(tmp.File("det"));
  ASSERT_TRUE(agents.ok()) << agents.status().ToString();
  EXPECT_EQ(*agents, (std::vector<std::string>{"ego", "10", "2", "b"}));
  Result<std::vector<std::string>> none = ListAgents(tmp.File("missing"));
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST(DatasetStatsTest, MalformedDetectionLineNamesFileAndLine) {
  TempDir tmp;
  WriteLayout(tmp.path(), {"ego", "1"}, TwoAgentScene());
  WriteRaw(tmp.File("detection/1/0001.txt"),
           "5,2,0,0,0,0,0.7,1.5,1.8,4.0,3,-1,4,0.1,0\n"
           "6,2,0,0,0,0,0.7,1.5,1.8,oops,3,-1,4,0.1,0\n");
  Result<DatasetStats> r = ComputeDatasetStats(tmp.path());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(r.status().message().find("detection/1/0001.txt:2"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("'l'"), std::string::npos) << r.status().message();
}

TEST(DatasetStatsTest, DetectionOutsideTheSeqmapRangeIsAnError) {
  TempDir tmp;
  WriteLayout(tmp.path(), {"ego", "1"}, TwoAgentScene());
  WriteRaw(tmp.File("detection/ego/0001.txt"), "9,2,0,0,0,0,0.7,1.5,1.8,4.0,3,-1,4,0.1,0\n");
  Result<DatasetStats> r = ComputeDatasetStats(tmp.path());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("detection/ego/0001.txt"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("frame 9"), std::string::npos) << r.status().message();
}

TEST(DatasetStatsTest, LabelFrameOutsideTheSeqmapRangeNamesTheFile) {
  TempDir tmp;
  WriteLayout(tmp.path(), {"ego"}, TwoAgentScene());
  WriteRaw(tmp.File("label/0001.txt"), "8 1 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 3 -1 4 0.1\n");
  Result<DatasetStats> r = ComputeDatasetStats(tmp.path());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("label/0001.txt"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("frame 8"), std::string::npos) << r.status().message();
}

TEST(DatasetStatsTest, MissingLabelFileAndMissingDirAreNotFound) {
  TempDir tmp;
  WriteLayout(tmp.path(), {"ego"}, TwoAgentScene());
  fs::remove(tmp.File("label/0001.txt"));
  Result<DatasetStats> r = ComputeDatasetStats(tmp.path());
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound);
  EXPECT_NE(r.status().message().find("label/0001.txt"), std::string::npos) << r.status().message();

  r = ComputeDatasetStats(tmp.File("nope"));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound);
  EXPECT_NE(r.status().message().find(tmp.File("nope")), std::string::npos) << r.status().message();
}

TEST(DatasetStatsRealDataTest, V2v4realTrainSplitCounts) {
  const std::string data = testing::EnvFolder("CDKF_DATA");
  if (data.empty()) GTEST_SKIP() << "CDKF_DATA is not set: skipping the V2V4Real train split";
  const std::string dir = data + "/v2v4real/train";
  if (!fs::is_directory(dir)) GTEST_SKIP() << dir << " is missing";
  Result<DatasetStats> r = ComputeDatasetStats(dir);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->sequences, 32);
  EXPECT_EQ(r->frames, 7105);
  EXPECT_EQ(r->gt_boxes, 92218);
  EXPECT_EQ(r->trajectories, 1730);
  EXPECT_EQ(r->agents, (std::vector<std::string>{"ego", "1"}));
  ASSERT_EQ(r->per_agent.size(), 2u);
  for (const AgentStats& a : r->per_agent) {
    EXPECT_GT(a.precision_2m, 0.0) << a.name;
    EXPECT_LE(a.precision_2m, 1.0) << a.name;
    EXPECT_GT(a.recall_2m, 0.0) << a.name;
    EXPECT_LE(a.recall_2m, 1.0) << a.name;
  }
  EXPECT_NEAR(r->seen_by_count[0] + r->seen_by_count[1] + r->seen_by_count[2], 1.0, 1e-9);
}

}  // namespace
}  // namespace cdkf::dataset
