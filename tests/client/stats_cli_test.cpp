// cdkf dataset-stats in-process through RunStats on small data sets written to a temp dir: the
// V2V4Real layout, and KITTI's folders (--det, --labels, --seqmap) with several classes.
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
  // One class: named above the table, no block of its own.
  EXPECT_TRUE(Contains(t, "\nclasses: car\n")) << t;
  EXPECT_FALSE(Contains(t, "car: gt boxes")) << t;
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
  EXPECT_EQ(j["dir"], tmp.path());
  ASSERT_EQ(j["classes"].size(), 1u) << j.dump();
  EXPECT_EQ(j["classes"][0]["name"], "car");
  EXPECT_EQ(j["classes"][0]["gt_boxes"], j["gt_boxes"]);
  EXPECT_EQ(j["classes"][0]["per_agent"], j["per_agent"]);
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

// KITTI folders, one sequence of 2 frames: labels with 2 Cars, 1 Pedestrian, 1 Van, 1 DontCare
// in frame 0 and 1 Car in frame 1; one detection folder with a Car on car 1 and a Pedestrian
// (type 1) 1 m from car 2 in frame 0, and a Car 30 m from anything in frame 1.
void WriteKittiFolders(const std::string& dir) {
  WriteRaw(dir + "/seqmap_val.txt", "0000 empty 000000 000002\n");
  WriteRaw(dir + "/label/0000.txt",
           "0 1 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 2 1.6 10 0.1\n"
           "0 2 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 -4 1.6 20 0.1\n"
           "0 3 Pedestrian 0 0 0 0 0 0 0 1.7 0.6 0.8 6 1.6 30 0.1\n"
           "0 4 Van 0 0 0 0 0 0 0 2.0 1.9 5.0 -8 1.6 40 0.1\n"
           "0 -1 DontCare -1 -1 -10 1 1 2 2 -1000 -1000 -1000 -10 -1 -1 -1\n"
           "1 1 Car 0 0 0 0 0 0 0 1.5 1.8 4.0 2 1.6 11 0.1\n");
  WriteRaw(dir + "/det/0000.txt",
           "0,2,0,0,0,0,5.0,1.5,1.8,4.0,2.1,1.6,10.1,0.1,0\n"
           "0,1,0,0,0,0,0.2,1.7,0.6,0.8,-4,1.6,21,0.1,0\n"
           "1,2,0,0,0,0,3.0,1.5,1.8,4.0,30,1.6,40,0.1,0\n");
}

StatsArgs KittiArgs(const testing::TempDir& tmp) {
  StatsArgs a;
  a.det = {"ego=" + tmp.File("det")};
  a.labels = tmp.File("label");
  a.seqmap = tmp.File("seqmap_val.txt");
  return a;
}

TEST(StatsCliTest, KittiFoldersGiveEachClassItsOwnCounts) {
  testing::TempDir tmp;
  WriteKittiFolders(tmp.path());
  StatsArgs a = KittiArgs(tmp);
  a.json = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunStats(a, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  EXPECT_EQ(j["labels"], tmp.File("label"));
  EXPECT_EQ(j["detections"]["ego"], tmp.File("det"));
  EXPECT_EQ(j["frames"].get<int>(), 3);
  EXPECT_EQ(j["gt_boxes"].get<int>(), 5);  // DontCare left out
  // Over all classes a detection matches any class: the car on car 1 and the pedestrian 1 m
  // from car 2; the far car matches nothing.
  EXPECT_DOUBLE_EQ(j["per_agent"][0]["precision_2m"].get<double>(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(j["per_agent"][0]["recall_2m"].get<double>(), 2.0 / 5.0);
  ASSERT_EQ(j["classes"].size(), 3u) << j.dump();
  EXPECT_EQ(j["classes"][0]["name"], "car");
  EXPECT_EQ(j["classes"][1]["name"], "pedestrian");
  EXPECT_EQ(j["classes"][2]["name"], "van");
  const nlohmann::json& car = j["classes"][0];
  EXPECT_EQ(car["gt_boxes"].get<int>(), 3);
  EXPECT_EQ(car["trajectories"].get<int>(), 2);
  EXPECT_EQ(car["frames"].get<int>(), 3);
  EXPECT_EQ(car["per_agent"][0]["detections"].get<int>(), 2);
  EXPECT_DOUBLE_EQ(car["per_agent"][0]["precision_2m"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(car["per_agent"][0]["recall_2m"].get<double>(), 1.0 / 3.0);
  const nlohmann::json& ped = j["classes"][1];
  EXPECT_EQ(ped["gt_boxes"].get<int>(), 1);
  EXPECT_EQ(ped["per_agent"][0]["detections"].get<int>(), 1);
  // Within the class the pedestrian detection (1 m from a car, 9 m from the pedestrian) misses.
  EXPECT_DOUBLE_EQ(ped["per_agent"][0]["precision_2m"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(ped["per_agent"][0]["recall_2m"].get<double>(), 0.0);
  const nlohmann::json& van = j["classes"][2];
  EXPECT_EQ(van["gt_boxes"].get<int>(), 1);
  EXPECT_EQ(van["per_agent"][0]["detections"].get<int>(), 0);
  EXPECT_TRUE(van["per_agent"][0]["precision_2m"].is_null()) << van.dump();

  a.json = false;
  std::ostringstream table;
  ASSERT_EQ(RunStats(a, table, err), 0) << err.str();
  const std::string t = table.str();
  EXPECT_TRUE(Contains(t, "\nclasses: car, pedestrian, van\n")) << t;
  for (const char* row : {"car: gt boxes", "pedestrian: agent ego: precision@2m",
                          "van: trajectory length [frames]: mean", "agent ego: recall@2m"}) {
    EXPECT_TRUE(Contains(t, row)) << row << "\n" << t;
  }
  EXPECT_FALSE(Contains(t, "car: frames")) << t;  // shared rows are not repeated
}

TEST(StatsCliTest, CompareKittiFoldersWithAV2V4RealFolderPairsClassRows) {
  testing::TempDir tmp;
  WriteKittiFolders(tmp.File("k"));
  WriteDataSet(tmp.File("v"), 1);
  StatsArgs a;
  a.det = {"ego=" + tmp.File("k/det")};
  a.labels = tmp.File("k/label");
  a.seqmap = tmp.File("k/seqmap_val.txt");
  a.compare = tmp.File("v");
  std::ostringstream out, err;
  ASSERT_EQ(RunStats(a, out, err), 0) << err.str();
  const std::string t = out.str();
  EXPECT_TRUE(Contains(t, "classes of " + tmp.File("v") + ": car\n")) << t;
  // A row only the KITTI side has: "-" for the other side, no ratio.
  std::istringstream lines(t);
  std::string line, ped_row;
  while (std::getline(lines, line)) {
    if (line.rfind("pedestrian: gt boxes ", 0) == 0) ped_row = line;
  }
  EXPECT_TRUE(ped_row.size() > 3 && ped_row.substr(ped_row.size() - 3) == "- |") << t;
}

TEST(StatsCliTest, BadFolderArgumentsAreExitTwoNamingWhat) {
  testing::TempDir tmp;
  WriteKittiFolders(tmp.path());
  auto run = [](const StatsArgs& a, const std::string& expected) {
    std::ostringstream out, err;
    EXPECT_EQ(RunStats(a, out, err), 2) << out.str();
    EXPECT_TRUE(Contains(err.str(), "cdkf dataset-stats: ")) << err.str();
    EXPECT_TRUE(Contains(err.str(), expected)) << expected << "\n" << err.str();
    EXPECT_TRUE(out.str().empty()) << out.str();
  };
  StatsArgs a = KittiArgs(tmp);
  a.dir = tmp.path();
  run(a, "not both");
  run(StatsArgs{}, "give DIR");
  a = KittiArgs(tmp);
  a.labels.clear();
  run(a, "--labels is missing");
  a = KittiArgs(tmp);
  a.seqmap.clear();
  run(a, "--seqmap is missing");
  a = KittiArgs(tmp);
  a.labels = tmp.File("no-labels");
  run(a, "label folder " + tmp.File("no-labels"));
  a = KittiArgs(tmp);
  a.det = {"ego"};
  run(a, "NAME=DIR");
  a = KittiArgs(tmp);
  WriteRaw(tmp.File("det/0000.txt"), "0,2,0,0,0,0,5.0,1.5,1.8,4.0,x,1.6,10.1,0.1,0\n");
  run(a, tmp.File("det/0000.txt") + ":1");
}

}  // namespace
}  // namespace cdkf::client
