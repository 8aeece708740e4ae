// cdkf track --dump-stages and cdkf eval's localization coverage, in-process on the bundled
// synthetic two-agent sample: every stage's result files are written and can be evaluated, the
// tracks stage is the --out output, and single mode refuses the option.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;

const char* const kStages[] = {"projected", "refined", "representatives", "tracks"};

std::string Sample() { return CDKF_SAMPLE_DIR; }

TrackArgs SampleTrack(const std::string& out, const std::string& stages) {
  TrackArgs a;
  a.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
  a.seqmap = Sample() + "/seqmap.txt";
  a.preset = "cdkf";
  a.out = out;
  a.dump_stages = stages;
  return a;
}

EvalArgs SampleEval(const std::string& results) {
  EvalArgs a;
  a.labels = Sample() + "/label";
  a.seqmap = Sample() + "/seqmap.txt";
  a.results = results;
  return a;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

int64_t CountLines(const std::string& path) {
  const std::string text = ReadFile(path);
  int64_t n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

std::set<std::string> FileNames(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename());
  return names;
}

std::string FirstLine(const std::string& path) {
  std::istringstream in(ReadFile(path));
  std::string line;
  std::getline(in, line);
  return line;
}

std::vector<std::string> Fields(const std::string& line, char separator) {
  std::vector<std::string> fields;
  std::istringstream in(line);
  std::string field;
  while (std::getline(in, field, separator)) fields.push_back(field);
  return fields;
}

// Lines of all files in a folder.
int64_t LinesIn(const std::string& dir) {
  int64_t n = 0;
  for (const std::string& name : FileNames(dir)) n += CountLines(dir + "/" + name);
  return n;
}

TEST(DumpStagesCliTest, WritesEveryStageAsResultFilesThatEvalScores) {
  testing::TempDir tmp;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(SampleTrack(tmp.File("out"), tmp.File("stages")), out, err), 0) << err.str();
  EXPECT_NE(out.str().find(tmp.File("stages")), std::string::npos) << out.str();
  const std::set<std::string> sequences = {"0000.txt", "0001.txt", "0002.txt"};
  for (const char* stage : kStages) {
    const std::string dir = tmp.File(std::string("stages/") + stage);
    ASSERT_TRUE(fs::is_directory(dir)) << dir;
    EXPECT_EQ(FileNames(dir), sequences) << stage;

    EvalArgs e = SampleEval(dir);
    e.json = true;
    std::ostringstream jout, jerr;
    ASSERT_EQ(RunEval(e, jout, jerr), 0) << stage << ": " << jerr.str();
    const nlohmann::json j = nlohmann::json::parse(jout.str())["metrics"];
    ASSERT_TRUE(j.contains("coverage")) << jout.str();
    ASSERT_TRUE(j.contains("mean_best_iou")) << jout.str();
    // Percentages, like the other metrics; the sample's detections find most cars.
    EXPECT_GT(j["coverage"].get<double>(), 50.0) << stage;
    EXPECT_LE(j["coverage"].get<double>(), 100.0) << stage;
    EXPECT_GT(j["mean_best_iou"].get<double>(), 10.0) << stage;
    EXPECT_LE(j["mean_best_iou"].get<double>(), 100.0) << stage;
    EXPECT_GT(j["coverage_gt"].get<int64_t>(), 0) << stage;

    e.json = false;
    std::ostringstream tout, terr;
    ASSERT_EQ(RunEval(e, tout, terr), 0) << terr.str();
    EXPECT_NE(tout.str().find("coverage "), std::string::npos) << tout.str();
    EXPECT_NE(tout.str().find("mean best IoU "), std::string::npos) << tout.str();
  }

  // The tracks stage is the --out output, file for file.
  for (const std::string& name : sequences) {
    EXPECT_EQ(ReadFile(tmp.File("stages/tracks/" + name)), ReadFile(tmp.File("out/" + name)))
        << name;
  }
  // Every input detection is one projected box; refinement moves boxes and keeps them all;
  // DBSCAN keeps one representative per cluster.
  const int64_t detections =
      LinesIn(Sample() + "/detection/ego") + LinesIn(Sample() + "/detection/1");
  EXPECT_EQ(LinesIn(tmp.File("stages/projected")), detections);
  EXPECT_EQ(LinesIn(tmp.File("stages/refined")), detections);
  const int64_t representatives = LinesIn(tmp.File("stages/representatives"));
  EXPECT_GT(representatives, 0);
  EXPECT_LT(representatives, detections);

  // A projected line carries the detection's box and score (the sample's boxes are in the ego
  // frame already): the first ego detection of sequence 0000, frame 0, with stage id 1.
  // Detection columns: frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,yaw,alpha; result columns:
  // frame id type truncation occlusion alpha x1 y1 x2 y2 h w l x y z yaw score.
  const std::vector<std::string> det = Fields(FirstLine(Sample() + "/detection/ego/0000.txt"), ',');
  const std::vector<std::string> res =
      Fields(FirstLine(tmp.File("stages/projected/0000.txt")), ' ');
  ASSERT_EQ(det.size(), 15u);
  ASSERT_EQ(res.size(), 18u);
  EXPECT_EQ(res[0], "0");
  EXPECT_EQ(res[1], "1");
  EXPECT_EQ(res[2], "Car");
  for (int k = 0; k < 7; ++k) EXPECT_NEAR(std::stod(res[10 + k]), std::stod(det[7 + k]), 1e-6) << k;
  EXPECT_NEAR(std::stod(res[17]), std::stod(det[6]), 1e-6);
}

TEST(DumpStagesCliTest, TracksAreThoseOfARunWithoutTheOption) {
  testing::TempDir tmp;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(SampleTrack(tmp.File("with"), tmp.File("stages")), out, err), 0) << err.str();
  ASSERT_EQ(RunTrack(SampleTrack(tmp.File("without"), ""), out, err), 0) << err.str();
  EXPECT_FALSE(fs::exists(tmp.File("without/projected")));
  for (const std::string& name : FileNames(tmp.File("without"))) {
    EXPECT_EQ(ReadFile(tmp.File("with/" + name)), ReadFile(tmp.File("without/" + name))) << name;
  }
  EXPECT_EQ(FileNames(tmp.File("with")), FileNames(tmp.File("without")));
}

TEST(DumpStagesCliTest, SingleModeIsRejectedNamingTheOption) {
  testing::TempDir tmp;
  TrackArgs a = SampleTrack(tmp.File("out"), tmp.File("stages"));
  a.mode = "single";
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_NE(err.str().find("--dump-stages"), std::string::npos) << err.str();
  EXPECT_FALSE(fs::exists(tmp.File("stages")));
  EXPECT_FALSE(fs::exists(tmp.File("out")));
}

}  // namespace
}  // namespace cdkf::client
