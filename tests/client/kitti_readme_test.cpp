// The README's KITTI section, run as written on the shared KITTI data through the real binaries
// (its paths ../shared/data/kitti taken from CDKF_DATA), and cdkf dataset-stats per class on the
// shared V2V4Real and KITTI data. Skipped without CDKF_DATA.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "readme_blocks.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

namespace fs = std::filesystem;

using testing::ReadAll;
using testing::Readme;
using testing::ReplaceAll;
using testing::ShellBlockAfter;

std::string KittiData() {
  const std::string data = testing::EnvFolder("CDKF_DATA");
  if (data.empty() || !fs::is_directory(data + "/kitti/label")) return "";
  return data + "/kitti";
}

TEST(KittiReadmeTest, TheKittiSectionRunsAsWrittenAndItsNumbersAreTheOutput) {
  const std::string kitti = KittiData();
  if (kitti.empty()) GTEST_SKIP() << "CDKF_DATA is unset or has no kitti/ folder";
  const std::string readme = Readme();
  std::string block = ShellBlockAfter(readme, "### KITTI tracking, as AB3DMOT runs it");
  ASSERT_FALSE(block.empty()) << "README.md has no KITTI section with a sh block";
  // As written, but with CDKF_DATA for ../shared/data and this build's binary.
  ASSERT_NE(block.find("K=../shared/data/kitti\n"), std::string::npos) << block;
  ReplaceAll(&block, "K=../shared/data/kitti\n", "K=" + fs::absolute(kitti).string() + "\n");
  ReplaceAll(&block, "build/bin/cdkf ", testing::BinPath("cdkf") + " ");
  testing::TempDir tmp;
  std::ofstream(tmp.File("kitti.sh")) << block;
  std::string out;
  ASSERT_EQ(support::Shell("cd " + tmp.path() + " && bash -euo pipefail kitti.sh 2>&1", &out), 0)
      << block << "\n"
      << out;

  // One result file per sequence of the seqmap, each with tracks.
  std::ifstream seqmap(kitti + "/seqmap_val.txt");
  int sequences = 0;
  for (std::string line; std::getline(seqmap, line);) {
    if (line.empty()) continue;
    ++sequences;
    const std::string file = tmp.File("out/kitti-ab3dmot/" + line.substr(0, 4) + ".txt");
    EXPECT_TRUE(fs::exists(file) && fs::file_size(file) > 0) << file;
  }
  int files = 0;
  for (const auto& e : fs::directory_iterator(tmp.File("out/kitti-ab3dmot"))) {
    files += e.is_regular_file() ? 1 : 0;
  }
  EXPECT_EQ(files, sequences);
  ASSERT_GT(sequences, 0);

  // The eval table: class car, the header, and the numbers the README quotes.
  std::istringstream lines(out);
  std::string line, row;
  nlohmann::json j;
  bool header = false;
  while (std::getline(lines, line)) {
    if (line.rfind("CDKF-Track evaluation: class car, protocol ab3dmot", 0) == 0) header = true;
    if (header && row.empty() && line.find("sAMOTA") == std::string::npos &&
        line.rfind("CDKF-Track", 0) != 0) {
      row = line;
    }
    if (!line.empty() && line[0] == '{') j = nlohmann::json::parse(line, nullptr, false);
  }
  ASSERT_TRUE(header) << out;
  double samota, amota, amotp, mota, motp, mt, ml;
  long ids, frag, tp, fp, fn;
  ASSERT_EQ(std::sscanf(row.c_str(), "%lf %lf %lf %lf %lf %lf %lf %ld %ld %ld %ld %ld", &samota,
                        &amota, &amotp, &mota, &motp, &mt, &ml, &ids, &frag, &tp, &fp, &fn),
            12)
      << row;
  EXPECT_GT(samota, 80.0) << row;
  EXPECT_LE(samota, 100.0) << row;
  char quoted[256];
  std::snprintf(quoted, sizeof quoted,
                "sAMOTA %.2f, MOTA %.2f, MOTP %.2f, IDS %ld, FRAG %ld, FP %ld, FN %ld", samota,
                mota, motp, ids, frag, fp, fn);
  EXPECT_NE(readme.find(quoted), std::string::npos) << "README.md should quote: " << quoted;

  // eval --protocol 3d --json: every metric, class car, the seqmap's sequences.
  ASSERT_TRUE(j.is_object()) << out;
  EXPECT_EQ(j["class"], "car");
  EXPECT_EQ(j["protocol"], "3d");
  EXPECT_EQ(j["sequences"].get<int>(), sequences);
  for (const char* k :
       {"samota", "amota", "amotp", "mota", "motp", "mt", "ml", "ids", "frag", "tp", "fp", "fn"}) {
    EXPECT_TRUE(j["metrics"].contains(k) && j["metrics"][k].is_number()) << k << ": " << j.dump();
  }
  EXPECT_GT(j["metrics"]["tp"].get<int>(), 0);
  EXPECT_LE(j["metrics"]["samota"].get<double>(), samota) << "3d counts more false positives";

  // dataset-stats: the classes of KITTI's labels, and each class's block.
  EXPECT_NE(out.find("\nclasses: car, pedestrian, cyclist, "), std::string::npos) << out;
  for (const char* r :
       {"car: gt boxes", "pedestrian: gt boxes", "van: gt boxes", "car: agent ego: recall@2m"}) {
    EXPECT_NE(out.find(r), std::string::npos) << r;
  }
}

TEST(KittiReadmeTest, DatasetStatsPerClassOnTheSharedData) {
  const std::string kitti = KittiData();
  if (kitti.empty()) GTEST_SKIP() << "CDKF_DATA is unset or has no kitti/ folder";
  std::string out;
  const std::string det = kitti + "/detection/pointrcnn_Car_val";
  ASSERT_EQ(
      support::Shell(testing::BinPath("cdkf") + " dataset-stats --det ego=" + det + " --labels " +
                         kitti + "/label --seqmap " + kitti + "/seqmap_val.txt --json",
                     &out),
      0)
      << out;
  const nlohmann::json k = nlohmann::json::parse(out, nullptr, false);
  ASSERT_TRUE(k.is_object()) << out;
  int64_t gt = 0;
  int64_t car_detections = -1, pedestrian_detections = -1;
  for (const nlohmann::json& c : k["classes"]) {
    gt += c["gt_boxes"].get<int64_t>();
    EXPECT_EQ(c["frames"], k["frames"]) << c["name"];
    if (c["name"] == "car") car_detections = c["per_agent"][0]["detections"].get<int64_t>();
    if (c["name"] == "pedestrian") {
      pedestrian_detections = c["per_agent"][0]["detections"].get<int64_t>();
    }
  }
  EXPECT_EQ(gt, k["gt_boxes"].get<int64_t>()) << "the classes partition the ground truth";
  // PointRCNN Car detections: every detection is a car.
  EXPECT_EQ(car_detections, k["per_agent"][0]["detections"].get<int64_t>());
  EXPECT_EQ(pedestrian_detections, 0);

  const std::string v2v = testing::EnvFolder("CDKF_DATA") + "/v2v4real/train";
  if (!fs::is_directory(v2v)) GTEST_SKIP() << "CDKF_DATA has no v2v4real/train";
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " dataset-stats " + v2v + " --json", &out), 0)
      << out;
  const nlohmann::json v = nlohmann::json::parse(out, nullptr, false);
  ASSERT_TRUE(v.is_object()) << out;
  ASSERT_EQ(v["classes"].size(), 1u) << "V2V4Real has Car only";
  EXPECT_EQ(v["classes"][0]["name"], "car");
  EXPECT_EQ(v["classes"][0]["gt_boxes"], v["gt_boxes"]);
  EXPECT_EQ(v["classes"][0]["per_agent"], v["per_agent"]);
  EXPECT_EQ(v["gt_boxes"].get<int64_t>(), 92218);  // shared/data/README.md
}

}  // namespace
}  // namespace cdkf::client
