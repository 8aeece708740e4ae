// cdkf dataset-stats in-process through RunStats on small data sets written to a temp dir.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;

void WriteRaw(const std::string& path, const std::string& contents) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  ASSERT_TRUE(out) << path;
  out << contents;
}

// One sequence of 2 frames; 2 gt boxes in frame 0, 1 in frame 1; `scale` multiplies the number
// of ego detections (1 or 2 per frame) so that ratios are easy to check.
void WriteDataSet(const std::string& dir, int scale) {
  WriteRaw(dir + "/seqmap.txt", "0000 empty 000000 000001\n");
  WriteRaw(dir + "/label/0000.txt",
           "0 1 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 5 -1 0 0.1\n"
           "0 2 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 15 -1 0 0.1\n"
           "1 1 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 6 -1 0 0.1\n");
  std::string ego;
  for (int i = 0; i < scale; ++i) {
    ego += "0,2,0,0,0,0,0.9,1.5,1.8,4.0,5,-1,0,0.1,0\n";
    ego += "1,2,0,0,0,0,0.5,1.5,1.8,4.0,40,-1,0,0.1,0\n";
  }
  WriteRaw(dir + "/detection/ego/0000.txt", ego);
  WriteRaw(dir + "/detection/1/0000.txt", "0,2,0,0,0,0,0.25,1.5,1.8,4.0,15.5,-1,0,0.1,0\n");
}

bool Contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

TEST(StatsCliTest, TableHasEveryStatistic) {
  testing::TempDir tmp;
  WriteDataSet(tmp.path(), 1);
  StatsArgs a;
  a.dir = tmp.path();
  std::ostringstream out, err;
  ASSERT_EQ(RunStats(a, out, err), 0) << err.str();
  const std::string t = out.str();
  for (const char* name : {"statistic",
                           "value",
                           "sequences",
                           "frames",
                           "agents",
                           "gt boxes per frame: mean",
                           "gt boxes per frame: median",
                           "gt boxes per frame: p90",
                           "trajectories",
                           "trajectory length [frames]: mean",
                           "gt range [m]: max",
                           "gt range 0-10 m",
                           "gt range 90-100 m",
                           "gt range >= 100 m",
                           "agent ego: detections per frame",
                           "agent ego: score p25",
                           "agent ego: scores < 0.3",
                           "agent ego: precision@2m",
                           "agent 1: recall@2m",
                           "gt seen by no agent",
                           "gt seen by exactly one agent",
                           "gt seen by both agents"}) {
    EXPECT_TRUE(Contains(t, name)) << name << "\n" << t;
  }
  EXPECT_TRUE(Contains(t, "ego, 1")) << t;
  EXPECT_TRUE(err.str().empty()) << err.str();
}

TEST(StatsCliTest, JsonHasTheKeys) {
  testing::TempDir tmp;
  WriteDataSet(tmp.path(), 1);
  StatsArgs a;
  a.dir = tmp.path();
  a.json = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunStats(a, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  for (const char* key :
       {"sequences", "frames", "agents", "gt_boxes", "gt_per_frame", "trajectories",
        "trajectory_length", "gt_range", "per_agent", "visibility"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["frames"].get<int>(), 2);
  EXPECT_EQ(j["gt_boxes"].get<int>(), 3);
  EXPECT_EQ(j["agents"], nlohmann::json({"ego", "1"}));
  EXPECT_EQ(j["gt_range"]["histogram"]["fractions"].size(), 11u);
  const nlohmann::json& ego = j["per_agent"][0];
  EXPECT_EQ(ego["name"], "ego");
  EXPECT_DOUBLE_EQ(ego["precision_2m"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(ego["recall_2m"].get<double>(), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(ego["detections_per_frame"].get<double>(), 1.0);
  for (const char* key : {"mean", "p25", "p50", "p75", "below_0_3"}) {
    EXPECT_TRUE(ego["score"].contains(key)) << key;
  }
  const nlohmann::json& one = j["per_agent"][1];
  EXPECT_DOUBLE_EQ(one["recall_2m"].get<double>(), 1.0 / 3.0);  // 0.5 m from gt 2
  EXPECT_DOUBLE_EQ(one["score"]["below_0_3"].get<double>(), 1.0);
  // gt 1 of frame 0: ego; gt 2: agent 1; gt 1 of frame 1: nobody.
  EXPECT_DOUBLE_EQ(j["visibility"]["none"].get<double>(), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(j["visibility"]["one"].get<double>(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(j["visibility"]["all"].get<double>(), 0.0);
  EXPECT_EQ(j["visibility"]["by_count"].size(), 3u);
}

TEST(StatsCliTest, CompareGivesARatioColumnAndJsonAandB) {
  testing::TempDir tmp;
  WriteDataSet(tmp.File("a"), 1);
  WriteDataSet(tmp.File("b"), 2);
  StatsArgs args;
  args.dir = tmp.File("a");
  args.compare = tmp.File("b");
  std::ostringstream out, err;
  ASSERT_EQ(RunStats(args, out, err), 0) << err.str();
  const std::string t = out.str();
  EXPECT_TRUE(Contains(t, "ratio")) << t;
  EXPECT_TRUE(Contains(t, tmp.File("a"))) << t;
  EXPECT_TRUE(Contains(t, tmp.File("b"))) << t;
  // B has twice the ego detections: the row ends with the ratio 2.000.
  std::istringstream lines(t);
  std::string line, ego_row, frames_row;
  while (std::getline(lines, line)) {
    if (line.rfind("agent ego: detections per frame", 0) == 0) ego_row = line;
    if (line.rfind("frames ", 0) == 0) frames_row = line;
  }
  ASSERT_FALSE(ego_row.empty()) << t;
  EXPECT_TRUE(ego_row.size() >= 5 && ego_row.substr(ego_row.size() - 5) == "2.000") << ego_row;
  ASSERT_FALSE(frames_row.empty()) << t;
  EXPECT_TRUE(frames_row.substr(frames_row.size() - 5) == "1.000") << frames_row;

  args.json = true;
  std::ostringstream jout;
  ASSERT_EQ(RunStats(args, jout, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(jout.str());
  ASSERT_TRUE(j.contains("a"));
  ASSERT_TRUE(j.contains("b"));
  EXPECT_EQ(j["a"]["per_agent"][0]["detections"].get<int>(), 2);
  EXPECT_EQ(j["b"]["per_agent"][0]["detections"].get<int>(), 4);
}

TEST(StatsCliTest, CompareWithDifferentAgentNamesPairsByPosition) {
  testing::TempDir tmp;
  WriteDataSet(tmp.File("a"), 1);
  WriteDataSet(tmp.File("b"), 1);
  fs::rename(tmp.File("b/detection/1"), tmp.File("b/detection/7"));
  StatsArgs args;
  args.dir = tmp.File("a");
  args.compare = tmp.File("b");
  std::ostringstream out, err;
  ASSERT_EQ(RunStats(args, out, err), 0) << err.str();
  EXPECT_TRUE(Contains(out.str(), "agent 1/7: recall@2m")) << out.str();
  EXPECT_TRUE(Contains(out.str(), "agent ego: recall@2m")) << out.str();
}

TEST(StatsCliTest, NonexistentDirIsExitCodeTwoNamingThePath) {
  testing::TempDir tmp;
  StatsArgs a;
  a.dir = tmp.File("does-not-exist");
  std::ostringstream out, err;
  EXPECT_EQ(RunStats(a, out, err), 2);
  EXPECT_TRUE(Contains(err.str(), "cdkf dataset-stats: ")) << err.str();
  EXPECT_TRUE(Contains(err.str(), a.dir)) << err.str();
  EXPECT_TRUE(out.str().empty()) << out.str();

  WriteDataSet(tmp.File("a"), 1);
  a.dir = tmp.File("a");
  a.compare = tmp.File("missing-b");
  std::ostringstream out2, err2;
  EXPECT_EQ(RunStats(a, out2, err2), 2);
  EXPECT_TRUE(Contains(err2.str(), a.compare)) << err2.str();
}

}  // namespace
}  // namespace cdkf::client
