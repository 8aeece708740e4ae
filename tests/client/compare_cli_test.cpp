// cdkf compare through the real binaries and server (issue 30 items 2 and 7): runs of different
// data (fewer sequences, other labels) are refused, exit 2, naming the difference, as cdkf gate
// --run refuses such a baseline, unless --allow-different-data, and then every table says so;
// every delta has a seeded paired-bootstrap interval, and better / worse only where the interval
// excludes 0.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

int Cdkf(const std::string& args, std::string* out) {
  return support::Shell(testing::BinPath("cdkf") + " " + args + " 2>/dev/null", out);
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

class CompareCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    partition_ = "cdkf-compare-" + std::to_string(::getpid());
    server_ = std::make_unique<testing::ServerProcess>(tmp_.File("cdkf.sqlite"), partition_);
    p_ = " --partition " + partition_ + " --timeout 10000 --credentials " + tmp_.File("cred");
  }
  // Submits the sample with these labels and seqmap; returns its exit status.
  int Submit(const std::string& preset, const std::string& labels, const std::string& seqmap) {
    const std::string s = CDKF_SAMPLE_DIR;
    std::string out;
    return testing::RunBinary("submit --det ego=" + s + "/detection/ego --det 1=" + s +
                                  "/detection/1 --labels " + labels + " --seqmap " + seqmap +
                                  " --preset " + preset + " --name " + preset + p_,
                              &out);
  }
  testing::TempDir tmp_;
  std::string partition_, p_;
  std::unique_ptr<testing::ServerProcess> server_;
};

TEST_F(CompareCliTest, RunsOfDifferentDataAreRefusedNamingTheDifferenceUnlessAllowed) {
  const std::string s = CDKF_SAMPLE_DIR;
  // Two of the three sequences; and labels of sequence 0000 without its first box.
  const std::string two = tmp_.File("two.txt");
  {
    std::ifstream in(s + "/seqmap.txt");
    std::ofstream out(two);
    std::string line;
    for (int i = 0; i < 2 && std::getline(in, line); ++i) out << line << "\n";
  }
  const std::string labels = tmp_.File("labels");
  fs::copy(s + "/label", labels);
  {
    std::ifstream in(s + "/label/0000.txt");
    std::string first, rest, line;
    std::getline(in, first);
    while (std::getline(in, line)) rest += line + "\n";
    in.close();
    std::ofstream(labels + "/0000.txt", std::ios::trunc) << rest;
  }
  ASSERT_EQ(Submit("cdkf", s + "/label", s + "/seqmap.txt"), 0);
  ASSERT_EQ(Submit("ab3dmot", s + "/label", two), 0);
  ASSERT_EQ(Submit("ab3dmot", labels, s + "/seqmap.txt"), 0);

  std::string out;
  EXPECT_EQ(testing::RunBinary("compare 1 2" + p_, &out), 2);
  EXPECT_NE(out.find("run 1 vs run 2: 3 vs 2 sequences (0002 only in run 1); 120 vs 80 frames"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("--allow-different-data"), std::string::npos) << out;
  EXPECT_EQ(out.find("sAMOTA"), std::string::npos) << out;  // no table
  EXPECT_EQ(testing::RunBinary("compare 1 3 --json" + p_, &out), 2);
  EXPECT_NE(out.find("sequence 0000: "), std::string::npos) << out;
  EXPECT_NE(out.find("ground-truth boxes"), std::string::npos) << out;

  // Allowed: every table says so, the JSON names the difference, and a run whose sequences are
  // not the baseline's gets no interval.
  ASSERT_EQ(Cdkf("compare 1 2 3 --allow-different-data --per-sequence" + p_, &out), 0);
  EXPECT_EQ(Count(out, "DIFFERENT DATA (--allow-different-data): run 1 vs run 2"), 4u) << out;
  EXPECT_EQ(Count(out, "DIFFERENT DATA (--allow-different-data): run 1 vs run 3"), 4u) << out;
  EXPECT_NE(out.find("run 2: no intervals and no marks"), std::string::npos) << out;
  ASSERT_EQ(Cdkf("compare 1 2 3 --allow-different-data --json" + p_, &out), 0);
  const json j = json::parse(out);
  EXPECT_FALSE(j["data"]["same"].get<bool>());
  ASSERT_EQ(j["data"]["differences"].size(), 2u);
  EXPECT_EQ(j["data"]["differences"][0]["run"], 2);
  EXPECT_FALSE(j["runs"][1]["paired"].get<bool>());
  EXPECT_TRUE(j["runs"][1]["interval"]["3d"]["samota"].is_null());
  EXPECT_TRUE(j["runs"][2]["paired"].get<bool>());

  // cdkf gate --run refuses the same baseline through the same check, under either flag name.
  ASSERT_EQ(Cdkf("summary 1 --json" + p_, &out), 0);
  std::ofstream(tmp_.File("run1.json")) << out;
  const std::string gate = "gate --run 2 --protocol 3d --baseline " + tmp_.File("run1.json") +
                           " --partition " + partition_ + " --timeout 10000";
  EXPECT_EQ(testing::RunBinary(gate, &out), 2);
  EXPECT_NE(out.find("3 vs 2 sequences (0002 only in the baseline)"), std::string::npos) << out;
  EXPECT_NE(testing::RunBinary(gate + " --allow-different-data", &out), 2) << out;
  EXPECT_NE(out.find("compared anyway"), std::string::npos) << out;
  EXPECT_EQ(server_->Stop(), 0);
}

TEST_F(CompareCliTest, EveryDeltaHasASeededIntervalAndIsMarkedOnlyWhereItExcludesZero) {
  const std::string s = CDKF_SAMPLE_DIR;
  ASSERT_EQ(Submit("cdkf", s + "/label", s + "/seqmap.txt"), 0);
  ASSERT_EQ(Submit("ab3dmot", s + "/label", s + "/seqmap.txt"), 0);
  std::string out, again;
  ASSERT_EQ(Cdkf("compare 1 2 --json --seed 5 --bootstrap 400 --confidence 0.9" + p_, &out), 0);
  ASSERT_EQ(Cdkf("compare 1 2 --json --seed 5 --bootstrap 400 --confidence 0.9" + p_, &again), 0);
  EXPECT_EQ(out, again);  // seeded: reproducible
  const json j = json::parse(out);
  EXPECT_TRUE(j["data"]["same"].get<bool>());
  EXPECT_EQ(j["bootstrap"]["resamples"], 400);
  EXPECT_EQ(j["bootstrap"]["sequences"], 3);
  int intervals = 0;
  for (const char* p : {"3d", "ab3dmot"}) {
    const json& r = j["runs"][1];
    for (const auto& [key, delta] : r["delta"][p].items()) {
      const json& in = r["interval"][p][key];
      const std::string mark = r["mark"][p][key].get<std::string>();
      if (!in.is_array()) continue;
      ++intervals;
      const double low = in[0].get<double>(), high = in[1].get<double>();
      // Centred on the stored difference: it lies inside (at two decimals).
      EXPECT_LE(low, delta.get<double>() + 0.011) << p << " " << key;
      EXPECT_GE(high, delta.get<double>() - 0.011) << p << " " << key;
      if (key == "tp") {
        EXPECT_EQ(mark, "") << key;
      } else if (low <= 0 && high >= 0 && !(low == 0 && high == 0 && delta == 0)) {
        EXPECT_EQ(mark, "~") << p << " " << key << " " << in;
      } else if (low > 0 || high < 0) {
        EXPECT_TRUE(mark == "better" || mark == "worse") << p << " " << key << " " << in;
      }
    }
    const json& f = j["runs"][1]["families"][p];
    EXPECT_EQ(f["disagree"].get<bool>(), !f["better"].empty() && !f["worse"].empty());
  }
  EXPECT_GT(intervals, 30);
  // The baseline against itself: intervals [0, 0] and no marks.
  ASSERT_EQ(Cdkf("compare 1 1 --json" + p_, &out), 0);
  const json same = json::parse(out);
  EXPECT_EQ(same["runs"][1]["interval"]["3d"]["samota"], (json{0.0, 0.0}));
  EXPECT_EQ(same["runs"][1]["mark"]["3d"]["samota"], "");
  // The table: intervals in the cells, the method above them; usage errors exit 2.
  ASSERT_EQ(Cdkf("compare 1 2" + p_, &out), 0);
  EXPECT_NE(out.find("95% paired bootstrap over the 3 sequences (1000 resamples, seed 1)"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("approximate"), std::string::npos) << out;
  EXPECT_NE(out.find("vs 1 [95% interval]"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("compare 1 2 --bootstrap 0" + p_, &out), 2);
  EXPECT_EQ(testing::RunBinary("compare 1 2 --confidence 1" + p_, &out), 2);
  EXPECT_NE(out.find("--confidence"), std::string::npos) << out;
  EXPECT_EQ(server_->Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
