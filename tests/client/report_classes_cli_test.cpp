// cdkf report --results of tracks of two classes, through the real binary: the page names the
// classes, has the mean and each class's summary, per-sequence tables and sweeps, and its numbers
// are cdkf eval's; with one class it names that class.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

// A metric as the page's tables print it.
std::string TwoDecimals(const nlohmann::json& v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.2f", v.get<double>());
  return buf;
}

namespace fs = std::filesystem;
using nlohmann::json;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// KITTI-format labels and detections of two sequences of 30 frames: three cars driving along x
// and two pedestrians walking along z (each missed in every 7th frame), a Van (an ignored
// neighbour of car) and a DontCare region; 2D boxes 100 px high.
void WriteTwoClassScene(const std::string& dir) {
  fs::create_directories(dir + "/label");
  fs::create_directories(dir + "/det");
  std::ofstream(dir + "/seqmap.txt") << "0000 empty 000000 000029\n0001 empty 000000 000029\n";
  for (const char* seq : {"0000", "0001"}) {
    std::ofstream labels(dir + "/label/" + seq + ".txt"), det(dir + "/det/" + seq + ".txt");
    const double shift = seq[3] == '1' ? 5.0 : 0.0;
    for (int f = 0; f < 30; ++f) {
      char line[320];
      labels << f << " -1 DontCare -1 -1 -10 0 0 20 20 -1000 -1000 -1000 -10 -1 -1 -1\n";
      std::snprintf(line, sizeof line, "%d 9 Van 0 0 0 300 100 400 200 2.2 2.0 5.0 %.3f 1.6 40 0\n",
                    f, -12.0 + shift);
      labels << line;
      for (int k = 0; k < 5; ++k) {
        const bool car = k < 3;
        const double x = car ? 4.0 * k - 4 + 0.4 * f + shift : 8.0 * k - 28 + shift;
        const double z = car ? 12.0 + 6 * k : 8.0 + 0.15 * f;
        const double h = car ? 1.5 : 1.7, w = car ? 1.7 : 0.6, l = car ? 4.2 : 0.8;
        std::snprintf(line, sizeof line,
                      "%d %d %s 0 0 0 500 100 600 200 %.2f %.2f %.2f %.3f 1.6 %.3f 0\n", f, k,
                      car ? "Car" : "Pedestrian", h, w, l, x, z);
        labels << line;
        if ((f + 2 * k) % 7 == 0) continue;
        const double dx = 0.04 * std::sin(f + k), dz = 0.04 * std::cos(3 * f + k);
        std::snprintf(line, sizeof line,
                      "%d,%d,500,100,600,200,%.3f,%.2f,%.2f,%.2f,%.3f,1.6,%.3f,0,0\n", f,
                      car ? 2 : 1, 0.95 - 0.1 * k, h, w, l, x + dx, z + dz);
        det << line;
      }
    }
  }
}

std::string Args(const std::string& d, const std::string& results) {
  return " --labels " + d + "/label --seqmap " + d + "/seqmap.txt --results " + results;
}

json EvalJson(const std::string& args) {
  std::string out;
  EXPECT_EQ(support::Shell(testing::BinPath("cdkf") + " eval --json" + args + " 2>/dev/null", &out),
            0)
      << out;
  return json::parse(out, nullptr, false);
}
// Its metrics (schema/json/eval.schema.json).
json EvalMetrics(const std::string& args) { return EvalJson(args)["metrics"]; }

// The <tr> of `id` in `html`, "" when missing.
std::string RowOf(const std::string& html, const std::string& id) {
  const size_t at = html.find("<tr id=\"" + id + "\">");
  return at == std::string::npos ? "" : html.substr(at, html.find("</tr>", at) - at);
}

TEST(ReportClassesCliTest, OfflineReportShowsEachClassAndTheirMean) {
  testing::TempDir tmp;
  const std::string d = tmp.path();
  WriteTwoClassScene(d);
  std::string out;
  ASSERT_EQ(testing::RunBinary("track --preset ab3dmot --det ego=" + d + "/det --seqmap " + d +
                                   "/seqmap.txt --out " + d + "/results",
                               &out),
            0)
      << out;
  ASSERT_EQ(testing::RunBinary("report" + Args(d, d + "/results") + " --out " + d + "/r", &out), 0)
      << out;
  const std::string html = Slurp(d + "/r/index.html");
  EXPECT_NE(html.find("<td>classes</td><td>car, pedestrian</td>"), std::string::npos);
  EXPECT_NE(html.find("id=\"summary-class\">Classes car, pedestrian"), std::string::npos);
  // A sweep per class and protocol, none of the mean.
  for (const char* id :
       {"sweep-car-3d", "sweep-car-ab3dmot", "sweep-pedestrian-3d", "sweep-pedestrian-ab3dmot"}) {
    EXPECT_TRUE(fs::exists(d + "/r/" + id + ".svg")) << id;
    EXPECT_NE(html.find("id=\"figure-" + std::string(id) + "\""), std::string::npos) << id;
  }
  EXPECT_FALSE(fs::exists(d + "/r/sweep-3d.svg"));

  // The numbers: the page's and summary.json's are cdkf eval's, per class and their mean.
  const json summary = json::parse(Slurp(d + "/r/summary.json"), nullptr, false);
  ASSERT_TRUE(summary.is_object());
  const json& e = summary["evaluation"];
  EXPECT_EQ(e["class"], "car,pedestrian");
  for (const char* protocol : {"3d", "ab3dmot"}) {
    const std::string p = protocol;
    const json mean_doc = EvalJson(Args(d, d + "/results") + " --protocol " + p);
    ASSERT_EQ(mean_doc["class"], "car,pedestrian") << mean_doc.dump();
    const json mean = mean_doc["metrics"];
    for (const char* k : {"samota", "amota", "mota", "ids", "tp", "fp", "fn"}) {
      EXPECT_EQ(e["overall"][p][k], mean[k]) << p << " " << k;
    }
    EXPECT_NE(RowOf(html, "summary-" + p).find("<td>" + TwoDecimals(mean["samota"]) + "</td>"),
              std::string::npos)
        << RowOf(html, "summary-" + p);
    for (const char* c : {"car", "pedestrian"}) {
      const json one = EvalMetrics(Args(d, d + "/results") + " --protocol " + p + " --class " + c);
      for (const char* k : {"samota", "amota", "mota", "ids", "tp", "fp", "fn"}) {
        EXPECT_EQ(e["classes"][c]["overall"][p][k], one[k]) << c << " " << p << " " << k;
      }
      EXPECT_GT(one["samota"].get<double>(), 50.0) << c << ": the scene is easy";
      const std::string row = RowOf(html, "summary-" + std::string(c) + "-" + p);
      EXPECT_NE(row.find("<td>" + std::string(c) + ", " + p + "</td><td>" +
                         TwoDecimals(one["samota"]) + "</td>"),
                std::string::npos)
          << row;
      for (const char* seq : {"0000", "0001"}) {
        EXPECT_FALSE(RowOf(html, "seq-" + std::string(c) + "-" + p + "-" + seq).empty())
            << c << " " << p << " " << seq;
      }
      ASSERT_TRUE(summary["sweep"][c][p].is_array()) << c << " " << p;
      EXPECT_GT(summary["sweep"][c][p].size(), 5u) << c << " " << p;
    }
    EXPECT_NE(e["classes"]["car"]["overall"][p]["samota"],
              e["classes"]["pedestrian"]["overall"][p]["samota"])
        << "two classes that evaluate alike would not tell them apart";
  }

  // One class: the page names it and has the protocols' tables and sweeps as before.
  fs::create_directories(d + "/cars");
  for (const char* seq : {"0000", "0001"}) {
    std::ifstream in(d + "/results/" + seq + ".txt");
    std::ofstream cars(d + "/cars/" + seq + ".txt");
    for (std::string line; std::getline(in, line);) {
      if (line.find(" Car ") != std::string::npos) cars << line << "\n";
    }
  }
  ASSERT_EQ(testing::RunBinary("report" + Args(d, d + "/cars") + " --out " + d + "/c", &out), 0)
      << out;
  const std::string one = Slurp(d + "/c/index.html");
  EXPECT_NE(one.find("<td>class</td><td>car</td>"), std::string::npos);
  EXPECT_NE(one.find("id=\"summary-class\">Class car.</p>"), std::string::npos);
  EXPECT_FALSE(RowOf(one, "summary-3d").empty());
  EXPECT_TRUE(RowOf(one, "summary-car-3d").empty());
  EXPECT_TRUE(fs::exists(d + "/c/sweep-3d.svg"));
  const json car_summary = json::parse(Slurp(d + "/c/summary.json"), nullptr, false);
  EXPECT_EQ(car_summary["evaluation"]["class"], "car");
  EXPECT_EQ(car_summary["evaluation"]["overall"]["3d"]["samota"],
            e["classes"]["car"]["overall"]["3d"]["samota"]);
  EXPECT_TRUE(car_summary["sweep"]["3d"].is_array());
}

}  // namespace
}  // namespace cdkf::client
