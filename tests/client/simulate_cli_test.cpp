// cdkf simulate in-process: the V2V4Real layout for every profile, byte-identical output for a
// seed, scene.json, the generated data through track + eval, and option errors.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;

const char* const kProfiles[] = {"v2v4real", "easy", "hard"};
const char* const kAgents[] = {"ego", "1", "2"};
const char* const kSequences[] = {"0000", "0001"};

SimulateArgs SmallScene(const std::string& out, const std::string& profile, uint64_t seed = 3) {
  SimulateArgs a;
  a.out = out;
  a.sequences = 2;
  a.frames = 30;
  a.agents = 3;
  a.seed = seed;
  a.profile = profile;
  return a;
}

std::string Describe(const SimulateArgs& a) {
  return "simulate --out " + a.out + " --sequences " + std::to_string(a.sequences) + " --frames " +
         std::to_string(a.frames) + " --agents " + std::to_string(a.agents) + " --seed " +
         std::to_string(a.seed) + " --profile " + a.profile;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every regular file under `root`, keyed by its path relative to root, with its bytes.
std::map<std::string, std::string> ReadTree(const std::string& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) {
      files[fs::relative(e.path(), root).generic_string()] = ReadFile(e.path());
    }
  }
  return files;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Runs RunSimulate and expects success; returns stdout.
std::string Simulate(const SimulateArgs& a) {
  std::ostringstream out, err;
  EXPECT_EQ(RunSimulate(a, out, err), 0) << Describe(a) << "\n" << err.str();
  return out.str();
}

TEST(SimulateCliTest, EveryProfileWritesTheWholeLayout) {
  for (const char* profile : kProfiles) {
    testing::TempDir tmp;
    const SimulateArgs a = SmallScene(tmp.File("scene"), profile);
    const std::string summary = Simulate(a);
    EXPECT_NE(summary.find(profile), std::string::npos) << summary;
    const fs::path root = a.out;
    EXPECT_TRUE(fs::is_regular_file(root / "seqmap.txt")) << Describe(a);
    EXPECT_TRUE(fs::is_regular_file(root / "scene.json")) << Describe(a);
    EXPECT_EQ(Lines(ReadFile(root / "seqmap.txt")),
              (std::vector<std::string>{"0000 empty 000000 000029", "0001 empty 000000 000029"}))
        << Describe(a);
    for (const char* seq : kSequences) {
      const std::string file = std::string(seq) + ".txt";
      EXPECT_TRUE(fs::is_regular_file(root / "label" / file)) << Describe(a) << " " << file;
      EXPECT_GT(fs::file_size(root / "label" / file), 0u) << Describe(a) << " " << file;
      for (const char* agent : kAgents) {
        for (const char* folder : {"detection", "detection_local", "pose"}) {
          const fs::path p = root / folder / agent / file;
          EXPECT_TRUE(fs::is_regular_file(p)) << Describe(a) << ": missing " << p;
        }
        // One pose line per frame: the frame and two 4x4 matrices.
        const std::vector<std::string> pose = Lines(ReadFile(root / "pose" / agent / file));
        ASSERT_EQ(pose.size(), 30u) << Describe(a) << " pose/" << agent << "/" << file;
        std::istringstream fields(pose[0]);
        std::vector<double> v;
        for (double x; fields >> x;) v.push_back(x);
        ASSERT_EQ(v.size(), 33u) << pose[0];
        if (std::string(agent) == "ego") {
          const double identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
          for (int k = 0; k < 16; ++k) {
            EXPECT_EQ(v[1 + k], identity[k]) << "reported ego_T_ego[" << k << "]: " << pose[0];
            EXPECT_EQ(v[17 + k], identity[k]) << "true ego_T_ego[" << k << "]: " << pose[0];
          }
        }
      }
    }
    // Nothing beyond the documented layout.
    for (const auto& [rel, bytes] : ReadTree(a.out)) {
      const std::string top = rel.substr(0, rel.find('/'));
      EXPECT_TRUE(top == "seqmap.txt" || top == "scene.json" || top == "label" ||
                  top == "detection" || top == "detection_local" || top == "pose")
          << Describe(a) << ": unexpected " << rel;
    }
  }
}

TEST(SimulateCliTest, SameSeedGivesByteIdenticalFiles) {
  for (const char* profile : kProfiles) {
    testing::TempDir tmp;
    const SimulateArgs a = SmallScene(tmp.File("a"), profile, 17);
    const SimulateArgs b = SmallScene(tmp.File("b"), profile, 17);
    Simulate(a);
    Simulate(b);
    const auto fa = ReadTree(a.out), fb = ReadTree(b.out);
    ASSERT_EQ(fa.size(), 2u + 2u + 2u * 3u * 3u) << Describe(a);  // index, labels, per agent
    ASSERT_EQ(fa.size(), fb.size()) << Describe(a);
    for (const auto& [rel, bytes] : fa) {
      const auto it = fb.find(rel);
      ASSERT_NE(it, fb.end()) << Describe(b) << ": missing " << rel;
      EXPECT_TRUE(bytes == it->second)
          << Describe(a) << " vs --out " << b.out << ": " << rel << " differs";
    }
  }
}

TEST(SimulateCliTest, DifferentSeedGivesDifferentLabels) {
  for (const char* profile : kProfiles) {
    testing::TempDir tmp;
    const SimulateArgs a = SmallScene(tmp.File("a"), profile, 17);
    const SimulateArgs b = SmallScene(tmp.File("b"), profile, 18);
    Simulate(a);
    Simulate(b);
    for (const char* seq : kSequences) {
      const std::string file = std::string(seq) + ".txt";
      EXPECT_NE(ReadFile(fs::path(a.out) / "label" / file),
                ReadFile(fs::path(b.out) / "label" / file))
          << Describe(a) << " vs seed " << b.seed << ": label/" << file;
    }
  }
}

TEST(SimulateCliTest, SceneJsonRecordsSeedProfileAndAgents) {
  for (const char* profile : kProfiles) {
    testing::TempDir tmp;
    const SimulateArgs a = SmallScene(tmp.File("scene"), profile, 123456789012345ULL);
    Simulate(a);
    const std::string text = ReadFile(fs::path(a.out) / "scene.json");
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(text)) << Describe(a) << "\n" << text;
    EXPECT_EQ(j.at("seed").get<uint64_t>(), a.seed) << Describe(a);
    EXPECT_EQ(j.at("profile").get<std::string>(), profile) << Describe(a);
    EXPECT_EQ(j.at("agents").get<std::vector<std::string>>(),
              (std::vector<std::string>{"ego", "1", "2"}))
        << Describe(a);
    EXPECT_EQ(j.at("sequences").get<int>(), 2) << Describe(a);
    EXPECT_EQ(j.at("frames").get<int>(), 30) << Describe(a);
    ASSERT_TRUE(j.at("per_sequence").is_array()) << Describe(a);
    EXPECT_EQ(j.at("per_sequence").size(), 2u) << Describe(a);
    EXPECT_TRUE(j.at("parameters").is_object()) << Describe(a);
  }
}

TEST(SimulateCliTest, TrackThenEvalOnGeneratedDataFindsTruePositives) {
  for (const char* profile : kProfiles) {
    testing::TempDir tmp;
    const SimulateArgs sim = SmallScene(tmp.File("scene"), profile, 5);
    Simulate(sim);
    TrackArgs track;
    for (const char* agent : kAgents) {  // ego first
      track.det.push_back(std::string(agent) + "=" + sim.out + "/detection/" + agent);
    }
    track.seqmap = sim.out + "/seqmap.txt";
    track.mode = "aggregate";
    track.out = tmp.File("tracks");
    std::ostringstream tout, terr;
    ASSERT_EQ(RunTrack(track, tout, terr), 0) << Describe(sim) << "\n" << terr.str();
    for (const char* seq : kSequences) {
      EXPECT_TRUE(fs::is_regular_file(fs::path(track.out) / (std::string(seq) + ".txt")))
          << Describe(sim) << ": no tracks for " << seq;
    }
    EvalArgs eval;
    eval.labels = sim.out + "/label";
    eval.seqmap = sim.out + "/seqmap.txt";
    eval.results = track.out;
    eval.json = true;
    std::ostringstream eout, eerr;
    ASSERT_EQ(RunEval(eval, eout, eerr), 0) << Describe(sim) << "\n" << eerr.str();
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(eout.str())) << eout.str();
    EXPECT_GT(j.at("metrics").at("tp").get<int>(), 0) << Describe(sim) << "\n" << eout.str();
  }
}

TEST(SimulateCliTest, BadOptionsExitTwoNamingTheField) {
  testing::TempDir tmp;
  struct Case {
    const char* field;
    SimulateArgs args;
  };
  std::vector<Case> cases;
  cases.push_back({"agents", SmallScene(tmp.File("agents"), "v2v4real")});
  cases.back().args.agents = 0;
  cases.push_back({"frames", SmallScene(tmp.File("frames"), "v2v4real")});
  cases.back().args.frames = 0;
  cases.push_back({"profile", SmallScene(tmp.File("profile"), "nope")});
  for (const Case& c : cases) {
    std::ostringstream out, err;
    EXPECT_EQ(RunSimulate(c.args, out, err), 2) << Describe(c.args);
    EXPECT_NE(err.str().find(c.field), std::string::npos) << Describe(c.args) << "\n" << err.str();
    EXPECT_FALSE(fs::exists(c.args.out)) << Describe(c.args) << ": wrote output anyway";
  }
}

}  // namespace
}  // namespace cdkf::client
