// cdkf track's configuration options in-process: --print-config, --print-config-reference,
// --config errors, every preset on the bundled 2-agent sample, and eval of the cdkf preset's
// output.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/config_params.h"
#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;

std::string Sample() { return CDKF_SAMPLE_DIR; }

TrackArgs SampleTrack(const std::string& out) {
  TrackArgs a;
  a.det = {"ego=" + Sample() + "/detection/ego", "1=" + Sample() + "/detection/1"};
  a.seqmap = Sample() + "/seqmap.txt";
  a.out = out;
  return a;
}

bool Contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(TrackConfigCliTest, PrintConfigReferencePrintsTheGeneratedReference) {
  TrackArgs a;
  a.print_config_reference = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(a, out, err), 0) << err.str();
  EXPECT_EQ(out.str(), dataset::ConfigReference());
  EXPECT_EQ(err.str(), "");
}

TEST(TrackConfigCliTest, PrintConfigWithoutDetPrintsParsableJson) {
  for (const std::string& preset : dataset::PresetNames()) {
    TrackArgs a;
    a.preset = preset;
    a.print_config = true;
    std::ostringstream out, err;
    ASSERT_EQ(RunTrack(a, out, err), 0) << preset << ": " << err.str();
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(out.str())) << out.str();
    for (const char* key : {"graph_fusion", "clustering", "tracker", "wavelet"}) {
      EXPECT_TRUE(j.contains(key)) << preset << ": " << key;
      EXPECT_TRUE(j[key].is_object()) << preset << ": " << key;
    }
    EXPECT_EQ(out.str(), dataset::ConfigToJson(*dataset::PresetByName(preset))) << preset;
  }
  // Spot checks against the preset files.
  TrackArgs a;
  a.preset = "cdkf-paper";
  a.print_config = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(a, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  EXPECT_TRUE(j["wavelet"]["enabled"].get<bool>());
  EXPECT_EQ(j["wavelet"]["window"].get<int>(), 8);
  EXPECT_TRUE(j["graph_fusion"]["enabled"].get<bool>());
  EXPECT_EQ(j["tracker"]["affinity"].get<std::string>(), "ciou");
  EXPECT_EQ(j["tracker"]["motion"].get<std::string>(), "learned");
  EXPECT_EQ(j["error_model"].get<std::string>(), "none");
  TrackArgs b = a;
  b.preset = "cdkf";
  std::ostringstream out_b;
  ASSERT_EQ(RunTrack(b, out_b, err), 0) << err.str();
  const nlohmann::json k = nlohmann::json::parse(out_b.str());
  EXPECT_EQ(k["error_model"].get<std::string>(), "builtin");
  EXPECT_EQ(k["graph_fusion"]["anchor_weighting"].get<std::string>(), "best_localized");
  EXPECT_EQ(k["clustering"]["representative"].get<std::string>(), "best_localized");
  EXPECT_FALSE(k["wavelet"]["enabled"].get<bool>());
}

TEST(TrackConfigCliTest, PrintConfigOfAConfigFileShowsItsOverrides) {
  testing::TempDir tmp;
  const std::string path = tmp.File("mine.json");
  std::ofstream(path) << R"({"preset": "dbscan", "clustering": {"eps_m": 2.5}})";
  TrackArgs a;
  a.config = path;
  a.print_config = true;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(a, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  EXPECT_EQ(j["clustering"]["eps_m"].get<double>(), 2.5);
  EXPECT_TRUE(j["clustering"]["enabled"].get<bool>());
  EXPECT_FALSE(j["graph_fusion"]["enabled"].get<bool>());
}

TEST(TrackConfigCliTest, ConfigWithABadKeyExits2NamingTheKey) {
  testing::TempDir tmp;
  const std::string path = tmp.File("bad.json");
  std::ofstream(path) << R"({"preset": "cdkf", "tracker": {"max_agee": 3}})";
  TrackArgs a = SampleTrack(tmp.File("out"));
  a.config = path;
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_TRUE(Contains(err.str(), "tracker.max_agee")) << err.str();
  EXPECT_TRUE(Contains(err.str(), path)) << err.str();
  EXPECT_FALSE(fs::exists(tmp.File("out"))) << "nothing is tracked with a bad config";
  // The same with --print-config: the error comes first.
  a.print_config = true;
  std::ostringstream out2, err2;
  EXPECT_EQ(RunTrack(a, out2, err2), 2);
  EXPECT_TRUE(out2.str().empty()) << out2.str();
}

TEST(TrackConfigCliTest, ConfigWithAnOutOfRangeValueExits2) {
  testing::TempDir tmp;
  const std::string path = tmp.File("range.json");
  std::ofstream(path) << R"({"tracker": {"max_age": 0}})";
  TrackArgs a = SampleTrack(tmp.File("out"));
  a.config = path;
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_TRUE(Contains(err.str(), "tracker.max_age")) << err.str();
}

TEST(TrackConfigCliTest, UnknownPresetExits2) {
  testing::TempDir tmp;
  TrackArgs a = SampleTrack(tmp.File("out"));
  a.preset = "nope";
  std::ostringstream out, err;
  EXPECT_EQ(RunTrack(a, out, err), 2);
  EXPECT_TRUE(Contains(err.str(), "nope")) << err.str();
}

TEST(TrackConfigCliTest, EveryPresetTracksTheSample) {
  for (const std::string& preset : dataset::PresetNames()) {
    testing::TempDir tmp;
    TrackArgs a = SampleTrack(tmp.File("res"));
    a.preset = preset;
    std::ostringstream out, err;
    ASSERT_EQ(RunTrack(a, out, err), 0) << preset << ": " << err.str();
    EXPECT_TRUE(Contains(out.str(), "preset " + preset)) << out.str();
    for (const char* seq : {"0000", "0001", "0002"}) {
      const std::string file = tmp.File(std::string("res/") + seq + ".txt");
      ASSERT_TRUE(fs::exists(file)) << preset << ": " << file;
      EXPECT_GT(fs::file_size(file), 0u) << preset << ": " << file;
    }
  }
}

TEST(TrackConfigCliTest, ConfigFileTracksTheSample) {
  testing::TempDir tmp;
  const std::string path = tmp.File("mine.json");
  std::ofstream(path) << R"({"preset": "cdkf", "tracker": {"max_age": 3}})";
  TrackArgs a = SampleTrack(tmp.File("res"));
  a.config = path;
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(a, out, err), 0) << err.str();
  EXPECT_TRUE(Contains(out.str(), "config " + path)) << out.str();
  EXPECT_TRUE(fs::exists(tmp.File("res/0000.txt")));
}

TEST(TrackConfigCliTest, EvalOfTheCdkfPresetOutput) {
  testing::TempDir tmp;
  TrackArgs a = SampleTrack(tmp.File("cdkf"));
  a.preset = "cdkf";
  std::ostringstream out, err;
  ASSERT_EQ(RunTrack(a, out, err), 0) << err.str();
  EvalArgs e;
  e.labels = Sample() + "/label";
  e.seqmap = Sample() + "/seqmap.txt";
  e.results = tmp.File("cdkf");
  e.json = true;
  std::ostringstream jout, jerr;
  ASSERT_EQ(RunEval(e, jout, jerr), 0) << jerr.str();
  const nlohmann::json j = nlohmann::json::parse(jout.str())["metrics"];
  EXPECT_GT(j["tp"].get<int>(), 0) << jout.str();
  EXPECT_GE(j["samota"].get<double>(), 0.0);
  EXPECT_LE(j["samota"].get<double>(), 100.0);
  std::printf("[ sample   ] cdkf preset on data/sample: sAMOTA %.2f MOTA %.2f IDS %d FP %d FN %d\n",
              j["samota"].get<double>(), j["mota"].get<double>(), j["ids"].get<int>(),
              j["fp"].get<int>(), j["fn"].get<int>());
}

}  // namespace
}  // namespace cdkf::client
