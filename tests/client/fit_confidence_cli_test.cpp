// cdkf fit-confidence on the bundled synthetic sample (data/sample): the table, the model file
// that a tracker configuration loads (scores become probabilities, improbable tracks are not
// output), the --json form against schema/json/fit-confidence.schema.json, and argument errors.
// And the presets with the confidence model off: their result files on the sample are byte for
// byte those of the build before the model existed.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/sha256.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/dataset/track_confidence_io.h"
#include "commands.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;
using cdkf::testing::TempDir;

const std::string kSample = CDKF_SAMPLE_DIR;

FitConfidenceArgs SampleArgs() {
  FitConfidenceArgs args;
  args.data = kSample;
  args.train = "0000-0001";
  args.validate = "0002-0002";
  args.preset = "cdkf";
  return args;
}

// The result files of `cdkf track` on the sample, concatenated in seqmap order.
std::string Track(const TempDir& dir, const std::string& name, const std::string& preset,
                  const std::string& config = "") {
  TrackArgs t;
  t.det = {"ego=" + kSample + "/detection/ego", "1=" + kSample + "/detection/1"};
  t.seqmap = kSample + "/seqmap.txt";
  t.preset = preset;
  t.config = config;
  t.out = dir.File(name);
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(t, out, err), 0) << err.str();
  std::string all;
  for (const char* seq : {"0000", "0001", "0002"}) {
    Result<std::vector<std::string>> lines = dataset::ReadLines(t.out + "/" + seq + ".txt");
    EXPECT_TRUE(lines.ok());
    if (lines.ok())
      for (const std::string& l : *lines) all += l + "\n";
  }
  return all;
}

TEST(FitConfidenceCliTest, WritesAModelThatATrackerConfigurationLoads) {
  TempDir dir;
  FitConfidenceArgs args = SampleArgs();
  args.out = dir.File("confidence.json");
  std::ostringstream out, err;
  ASSERT_EQ(RunFitConfidence(args, out, err), 0) << err.str();
  const std::string text = out.str();
  EXPECT_NE(text.find("held out on 0002-0002"), std::string::npos) << text;
  EXPECT_NE(text.find("| [0.9, 1.0] |"), std::string::npos) << text;
  EXPECT_NE(text.find("| log_hits |"), std::string::npos) << text;
  EXPECT_NE(text.find("log-loss"), std::string::npos) << text;
  Result<tracker::TrackConfidenceModel> m = dataset::ReadTrackConfidence(args.out);
  ASSERT_TRUE(m.ok()) << m.status().message();
  ASSERT_TRUE(m->Valid());

  // The model beats the constant predictor on the held-out sequence (the sample's false
  // positives are short-lived single-agent boxes).
  std::ifstream in(args.out);
  const nlohmann::json doc = nlohmann::json::parse(in);
  const nlohmann::json& v = doc["fit"]["validation"];
  EXPECT_LT(v["log_loss"].get<double>(), v["log_loss_constant"].get<double>()) << v.dump();
  EXPECT_LT(v["brier"].get<double>(), v["brier_constant"].get<double>()) << v.dump();
  int64_t binned = 0;
  for (const auto& b : v["reliability"]) binned += b["count"].get<int64_t>();
  EXPECT_EQ(binned, v["samples"].get<int64_t>());

  // Tracking with it: every score a probability, the tracks below 0.5 left out in each frame.
  const std::string config = dir.File("with-confidence.json");
  std::ofstream(config) << R"({"preset": "cdkf", "confidence": {"model": ")" << args.out
                        << R"(", "min_probability": 0.5, "hold_until_confirmed": false}})";
  const std::string with = Track(dir, "with", "cdkf", config);
  const std::string off = dir.File("without-confidence.json");
  std::ofstream(off) << R"({"preset": "cdkf", "confidence": {"model": "none"}})";
  const std::string without = Track(dir, "without", "cdkf", off);
  size_t lines_with = 0, lines_without = 0;
  std::istringstream a(with), b(without);
  for (std::string line; std::getline(a, line); ++lines_with) {
    std::istringstream fields(line);
    std::string f;
    std::vector<std::string> all;
    while (fields >> f) all.push_back(f);
    ASSERT_EQ(all.size(), 18u) << line;
    const double score = std::stod(all[17]);
    EXPECT_GE(score, 0.5) << line;
    EXPECT_LE(score, 1.0) << line;
  }
  for (std::string line; std::getline(b, line);) ++lines_without;
  EXPECT_GT(lines_with, 0u);
  EXPECT_LT(lines_with, lines_without);
}

TEST(FitConfidenceCliTest, JsonFollowsItsSchema) {
  TempDir dir;
  std::string out, why;
  ASSERT_EQ(
      support::Shell(testing::BinPath("cdkf") + " fit-confidence --json --data " + kSample +
                         " --train 0000-0001 --validate 0002-0002 --preset ab3dmot 2>/dev/null",
                     &out),
      0)
      << out;
  const std::string file = dir.File("out.json");
  std::ofstream(file) << out;
  const std::string schema_dir = kSample + "/../../schema/json";
  EXPECT_EQ(
      support::Shell(
          "/usr/bin/python3 " + schema_dir + "/validate.py fit-confidence " + file + " 2>&1", &why),
      0)
      << why << "\n"
      << out;
  // The schema refuses what it does not allow.
  nlohmann::json doc = nlohmann::json::parse(out);
  doc["weight"].erase(0);
  std::ofstream(dir.File("bad.json")) << doc.dump();
  EXPECT_EQ(support::Shell("/usr/bin/python3 " + schema_dir + "/validate.py fit-confidence " +
                               dir.File("bad.json") + " 2>&1",
                           &why),
            1)
      << why;
  // And it is a model file.
  EXPECT_TRUE(dataset::ParseTrackConfidence(out, "stdout").ok());
}

TEST(FitConfidenceCliTest, ArgumentErrorsNameTheOption) {
  std::ostringstream out, err;
  FitConfidenceArgs overlap = SampleArgs();
  overlap.validate = "0001-0002";
  EXPECT_EQ(RunFitConfidence(overlap, out, err), 2);
  EXPECT_NE(err.str().find("--validate 0001-0002 and --train 0000-0001 share sequence 0001"),
            std::string::npos)
      << err.str();
  FitConfidenceArgs bad_range = SampleArgs();
  bad_range.train = "0000";
  err.str("");
  EXPECT_EQ(RunFitConfidence(bad_range, out, err), 2);
  EXPECT_NE(err.str().find("--train '0000': expected FIRST-LAST"), std::string::npos) << err.str();
  FitConfidenceArgs none = SampleArgs();
  none.train = "0100-0200";
  err.str("");
  EXPECT_EQ(RunFitConfidence(none, out, err), 2);
  EXPECT_NE(err.str().find("no sequence of the seqmap"), std::string::npos) << err.str();
}

// The SHA-256 of `cdkf track --preset P` on data/sample (the three result files concatenated),
// written by main's build before the confidence model existed (also identical on all 32 V2V4Real
// train sequences), but cdkf's: that preset has used the model since (hold until 0.2), and
// kCdkfWithoutConfidence is what it was before. A change of one of these on purpose updates the
// hash here.
const char kCdkfWithoutConfidence[] =
    "d3b962c85797290848d51f3fee3a9cb110f325f468deaebc4340ec20a5a010f4";
const std::map<std::string, std::string> kSampleResultsSha256 = {
    {"ab3dmot", "f33f10efe3cd0d1eafd713d72a320eb662273c60905b9967f89d3d999ebfa87b"},
    {"tracker-only", "d881241c728e8513fc50e7d4b415c45ee41504a3187c79c6eb2a934a9b4c543f"},
    {"dbscan", "6f2734e87280ac0cc8ca59672f3b9e0b7fe3410dc0d92e7d3c77526c32401fc7"},
    {"graph-dbscan", "42c415e7780de6de5c2ae77f3784ccc0bdd1349de791705f57f0c67f9043406a"},
    {"cdkf-paper", "7af602accbc6d6909306389fff2a09920d2ae7730ae84fc7e320c939f60b2d0f"},
    {"cdkf", "e09c5d8566a9476cfa68a3c4342087352ddb24df8df9687876cef343a4b9b96c"},
    {"cascade-fixed", "56e6ecf8830fa17e4414ae0c52502df07f5f2c34aa12ab099b8e3a1bba0e5621"},
    {"cascade", "6c70344a678abafdb45c575d1fca0462744394c0c92093738bba350d86d0ce07"}};

TEST(FitConfidenceCliTest, PresetsAreByteForByteAsPinned) {
  TempDir dir;
  ASSERT_EQ(dataset::PresetNames().size(), kSampleResultsSha256.size());
  for (const std::string& preset : dataset::PresetNames()) {
    EXPECT_EQ(dataset::Sha256Hex(Track(dir, preset, preset)), kSampleResultsSha256.at(preset))
        << preset;
  }
  // "model": "none" is cdkf as it was before the confidence model.
  const std::string config = dir.File("off.json");
  std::ofstream(config) << R"({"preset": "cdkf", "confidence": {"model": "none"}})";
  EXPECT_EQ(dataset::Sha256Hex(Track(dir, "off", "cdkf", config)), kCdkfWithoutConfidence);
}

}  // namespace
}  // namespace cdkf::client
