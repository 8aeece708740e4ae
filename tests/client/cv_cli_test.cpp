// cdkf cv through the real binaries on the bundled sample (3 sequences): folds of whole
// sequences that cover each sequence once and are the same for a seed; each fold's score is what
// cdkf track and cdkf eval give on that fold's sequences; mean and spread are the folds' mean and
// sample standard deviation; the error model and the learned filter are refitted on each fold's
// training part only (their fit never names the fold's own sequences), and a refitted confidence
// model is calibrated on the fold it did not see; bad arguments are refused naming what is wrong.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

json Cv(const std::string& args, std::string* err_out = nullptr) {
  std::string out;
  const int code =
      support::Shell(testing::BinPath("cdkf") + " cv --json " + args + " 2>/dev/null", &out);
  EXPECT_EQ(code, 0) << out;
  if (err_out != nullptr) *err_out = out;
  return json::parse(out, nullptr, false);
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CvCliTest, FoldsCoverEverySequenceOnceAndAFoldScoresAsTrackAndEvalDo) {
  const std::string s = CDKF_SAMPLE_DIR;
  // --refit none: the presets' own models, as cdkf track uses them.
  const std::string args =
      "--data " + s + " --folds 3 --seed 7 --refit none --preset ab3dmot --preset cdkf-paper";
  const json a = Cv(args);
  ASSERT_TRUE(a.is_object());
  EXPECT_EQ(a["sequences"], 3);
  EXPECT_EQ(a["frames"], 120);
  std::multiset<std::string> seen;
  for (const json& f : a["folds"])
    for (const json& name : f["test"]) seen.insert(name.get<std::string>());
  EXPECT_EQ(seen, (std::multiset<std::string>{"0000", "0001", "0002"}));
  // The same seed, the same folds and numbers.
  EXPECT_EQ(Cv(args), a);

  // Fold 1's score of cdkf-paper is cdkf track + cdkf eval on that fold's sequences.
  testing::TempDir tmp;
  const json& paper = a["candidates"][1];
  ASSERT_EQ(paper["name"], "cdkf-paper");
  const json& fold = a["folds"][0];
  std::string seqmap_text;
  {
    std::ifstream in(s + "/seqmap.txt");
    std::string line;
    while (std::getline(in, line))
      for (const json& name : fold["test"])
        if (line.rfind(name.get<std::string>() + " ", 0) == 0) seqmap_text += line + "\n";
  }
  std::ofstream(tmp.File("fold.txt")) << seqmap_text;
  std::string out;
  ASSERT_EQ(testing::RunBinary("track --det ego=" + s + "/detection/ego --det 1=" + s +
                                   "/detection/1 --seqmap " + tmp.File("fold.txt") +
                                   " --preset cdkf-paper --out " + tmp.File("results"),
                               &out),
            0)
      << out;
  for (const char* protocol : {"ab3dmot", "3d"}) {
    ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " eval --json --labels " + s +
                                 "/label --seqmap " + tmp.File("fold.txt") + " --results " +
                                 tmp.File("results") + " --protocol " + protocol +
                                 " --metrics ab3dmot,hota,identity" + " 2>/dev/null",
                             &out),
              0)
        << out;
    const json e = json::parse(out)["metrics"];
    const json& got = paper["folds"][0]["metrics"][protocol];
    for (const char* key : {"samota", "amota", "amotp", "mota", "mt", "ids", "hota", "idf1"}) {
      EXPECT_EQ(got[key], e[key]) << protocol << " " << key;
    }
  }
  // Mean and spread: the folds' mean and sample standard deviation.
  double sum = 0, values[3];
  for (int k = 0; k < 3; ++k) sum += values[k] = paper["folds"][k]["metrics"]["3d"]["hota"];
  const double mean = sum / 3;
  double ss = 0;
  for (double v : values) ss += (v - mean) * (v - mean);
  EXPECT_NEAR(paper["mean"]["3d"]["hota"].get<double>(), mean, 0.006);
  EXPECT_NEAR(paper["spread"]["3d"]["hota"].get<double>(), std::sqrt(ss / 2), 0.006);
  EXPECT_FALSE(paper["refitted"]["error_model"]);
  EXPECT_FALSE(paper["refitted"]["learned_filter"]);

  // The table: a row per candidate and protocol, mean ± spread, and the folds when asked.
  ASSERT_EQ(
      testing::RunBinary("cv --data " + s + " --folds 3 --preset ab3dmot --per-fold 2>&1", &out), 0)
      << out;
  EXPECT_NE(out.find("fold 1: "), std::string::npos) << out;
  EXPECT_NE(out.find(" ± "), std::string::npos) << out;
  EXPECT_NE(out.find("cdkf cv: 3/3: ab3dmot"), std::string::npos) << out;  // progress
}

TEST(CvCliTest, FittedModelsAreRefittedOnEachFoldsTrainingPartOnly) {
  const std::string s = CDKF_SAMPLE_DIR;
  testing::TempDir tmp;
  const std::string work = tmp.File("work");
  const bool trainer = std::filesystem::exists(testing::BinPath("cdkf-train"));
  const json r = Cv("--data " + s + " --folds 3 --preset cdkf --train-epochs 2 --work-dir " + work +
                    (trainer ? "" : " --refit error-model"));
  ASSERT_TRUE(r.is_object());
  const json& cdkf = r["candidates"][0];
  EXPECT_TRUE(cdkf["refitted"]["error_model"]);
  EXPECT_EQ(cdkf["refitted"]["learned_filter"], trainer);
  for (size_t k = 0; k < 3; ++k) {
    const std::string dir = work + "/fold-" + std::to_string(k + 1);
    const json model = json::parse(ReadAll(dir + "/error_model.json"));
    std::set<std::string> fitted;
    for (const json& name : model["fit"]["train"]) fitted.insert(name.get<std::string>());
    EXPECT_EQ(fitted.size(), 2u);
    for (const json& name : r["folds"][k]["test"]) {
      EXPECT_EQ(fitted.count(name.get<std::string>()), 0u)
          << "fold " << k + 1 << "'s error model was fitted on its own sequence " << name;
    }
    if (trainer) {
      EXPECT_TRUE(std::filesystem::exists(dir + "/learned_kf.bin")) << dir;
      const std::string log = ReadAll(dir + "/learned_kf.bin.log");
      for (const json& name : r["folds"][k]["test"]) {
        // cdkf-train names the sequences it trains and validates on.
        EXPECT_EQ(log.find(name.get<std::string>()), std::string::npos)
            << "fold " << k + 1 << " trained on or chose by its own sequence:\n"
            << log;
      }
    }
  }
}

// A candidate with a track confidence model gets one fitted on each fold's training part from
// its own tracks (tracker/track_confidence.h), never on the fold's sequences.
TEST(CvCliTest, TheConfidenceModelIsRefittedOnEachFoldsTrainingPart) {
  const std::string s = CDKF_SAMPLE_DIR;
  testing::TempDir tmp;
  std::string config;
  ASSERT_EQ(
      support::Shell(testing::BinPath("cdkf") + " track --preset cdkf --print-config", &config), 0);
  json c = json::parse(config);
  c["confidence"] = {{"model", "builtin"}, {"min_probability", 0.2}};
  c.erase("error_model_sha256");
  c["tracker"].erase("weights_sha256");
  std::ofstream(tmp.File("confidence.json")) << c.dump();
  const std::string work = tmp.File("work");
  const json r = Cv("--data " + s + " --folds 3 --refit error-model --work-dir " + work +
                    " --config " + tmp.File("confidence.json"));
  ASSERT_TRUE(r.is_object());
  EXPECT_TRUE(r["candidates"][0]["refitted"]["confidence"]);
  for (size_t k = 0; k < 3; ++k) {
    const std::string dir = work + "/fold-" + std::to_string(k + 1);
    std::string file;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.path().filename().string().rfind("confidence-", 0) == 0) file = e.path().string();
    ASSERT_FALSE(file.empty()) << dir;
    const json model = json::parse(ReadAll(file));
    EXPECT_EQ(model["fit"]["train"].size(), 2u);
    for (const json& name : r["folds"][k]["test"]) {
      for (const json& fitted : model["fit"]["train"]) EXPECT_NE(fitted, name) << file;
    }
  }

  // Its calibration on each held-out fold: one sample per output track-frame of the candidate
  // with the confidence off and the fold's refitted error model on the fold's sequences (cdkf
  // track's result lines), and the pooled one over the folds adds them up.
  const json& cand = r["candidates"][0];
  int64_t pooled_samples = 0, pooled_bins = 0;
  for (size_t k = 0; k < 3; ++k) {
    const std::string fold_dir = work + "/fold-" + std::to_string(k + 1);
    json off = c;
    off.erase("confidence");
    off["error_model"] = fold_dir + "/error_model.json";
    const std::string off_file = tmp.File("off-" + std::to_string(k) + ".json");
    std::ofstream(off_file) << off.dump();
    const std::string results = tmp.File("off-results-" + std::to_string(k));
    std::string log;  // cdkf cv's default agents: all, the ego first
    ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " track --det ego=" + s +
                                 "/detection/ego --det 1=" + s + "/detection/1 --seqmap " + s +
                                 "/seqmap.txt --config " + off_file + " --out " + results + " 2>&1",
                             &log),
              0)
        << log;
    const json& fold = cand["folds"][k];
    ASSERT_TRUE(fold.contains("calibration")) << fold.dump();
    const json& cal = fold["calibration"];
    int64_t lines = 0;
    for (const json& name : r["folds"][k]["test"]) {
      std::istringstream in(ReadAll(results + "/" + name.get<std::string>() + ".txt"));
      for (std::string line; std::getline(in, line);) lines += line.empty() ? 0 : 1;
    }
    EXPECT_EQ(cal["samples"].get<int64_t>(), lines) << "fold " << k + 1;
    int64_t binned = 0;
    for (const json& bin : cal["reliability"]) binned += bin["count"].get<int64_t>();
    EXPECT_EQ(binned, lines);
    EXPECT_GT(cal["base_rate"].get<double>(), 0.0);
    pooled_samples += lines;
  }
  ASSERT_TRUE(cand.contains("calibration"));
  EXPECT_EQ(cand["calibration"]["samples"].get<int64_t>(), pooled_samples);
  for (const json& bin : cand["calibration"]["reliability"])
    pooled_bins += bin["count"].get<int64_t>();
  EXPECT_EQ(pooled_bins, pooled_samples);
  // The table says so, with the reliability table.
  std::string text;
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " cv --data " + s +
                               " --folds 3 --refit error-model --config " +
                               tmp.File("confidence.json") + " 2>/dev/null",
                           &text),
            0);
  EXPECT_NE(text.find("on the held-out folds"), std::string::npos) << text;
  EXPECT_NE(text.find("| predicted | track-frames | mean predicted | observed true rate |"),
            std::string::npos)
      << text;
}

TEST(CvCliTest, BadArgumentsAreRefusedNamingWhatIsWrong) {
  const std::string s = CDKF_SAMPLE_DIR;
  std::string out;
  EXPECT_EQ(testing::RunBinary("cv --data " + s + " --folds 4 --preset ab3dmot 2>&1", &out), 2);
  EXPECT_NE(out.find("3 sequences cannot make 4 folds"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("cv --data " + s + " --sequences 0000 --preset ab3dmot 2>&1", &out),
            2);
  EXPECT_NE(out.find("--sequences '0000': expected FIRST-LAST"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("cv --data " + s + " --agents ego,nobody --folds 3 2>&1", &out), 2);
  EXPECT_NE(out.find("detection/nobody is not a directory"), std::string::npos) << out;
  // The learned filter cannot be refitted without cdkf-train: a copy of cdkf alone says so.
  testing::TempDir tmp;
  std::filesystem::copy_file(testing::BinPath("cdkf"), tmp.File("cdkf"));
  EXPECT_EQ(
      support::Shell(tmp.File("cdkf") + " cv --data " + s + " --folds 3 --preset cdkf 2>&1", &out),
      2);
  EXPECT_NE(out.find("cdkf-train (which refits it on each fold's training part) is not built"),
            std::string::npos)
      << out;
}

}  // namespace
}  // namespace cdkf::client
