// Several classes in one detection file, through the real binaries: `cdkf track` tracks each
// class apart (no track id carries two classes, ids unique across classes, each class's tracks
// the same as tracking that class's detections alone), and `cdkf eval` evaluates each class
// present and their mean, or the classes asked with --class.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

// Cars and pedestrians standing in the cars' boxes (the case a single tracker mixes up): labels
// and detections (the labels' boxes, a little off, every 9th detection missed) of one sequence.
// `which`: 0 both classes, 1 pedestrians only, 2 cars only (detections; labels always both).
void WriteScene(const std::string& dir, int which) {
  std::filesystem::create_directories(dir + "/label");
  std::filesystem::create_directories(dir + "/det");
  std::ofstream labels(dir + "/label/0000.txt"), det(dir + "/det/0000.txt");
  std::ofstream(dir + "/seqmap.txt") << "0000 empty 000000 000040\n";
  for (int f = 0; f < 40; ++f) {
    for (int k = 0; k < 3; ++k) {
      const double x = 6.0 * k + 0.3 * f, z = 10.0 + 2.0 * k - 0.05 * f;
      struct Obj {
        const char* name;
        int type, id;
        double h, w, l, x, z;
      };
      const Obj objs[] = {{"Car", 2, 10 + k, 1.5, 1.8, 4.0, x, z},
                          {"Pedestrian", 1, 20 + k, 1.7, 0.6, 0.8, x + 0.4, z - 0.3}};
      for (const Obj& o : objs) {
        char line[256];
        std::snprintf(line, sizeof line, "%d %d %s 0 0 0 0 0 0 0 %.3f %.3f %.3f %.3f 1.6 %.3f 0\n",
                      f, o.id, o.name, o.h, o.w, o.l, o.x, o.z);
        labels << line;
        if ((f + k + o.type) % 9 == 0) continue;
        if ((which == 1 && o.type != 1) || (which == 2 && o.type != 2)) continue;
        const double dx = 0.05 * std::sin(f + k), dz = 0.05 * std::cos(f * 2 + k);
        std::snprintf(line, sizeof line, "%d,%d,0,0,0,0,%.3f,%.3f,%.3f,%.3f,%.3f,1.6,%.3f,0,0\n", f,
                      o.type, 0.9 - 0.05 * k, o.h, o.w, o.l, o.x + dx, o.z + dz);
        det << line;
      }
    }
  }
}

// The result lines of a sequence by frame, and the types of each track id.
struct Tracks {
  std::map<int, std::set<std::string>> types;                     // id -> types
  std::map<std::string, std::vector<std::string>> boxes_by_type;  // type -> "frame box" lines
};
Tracks ReadTracks(const std::string& path) {
  Tracks t;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::istringstream f(line);
    int frame = 0, id = 0;
    std::string type;
    f >> frame >> id >> type;
    t.types[id].insert(type);
    std::string rest;
    std::getline(f, rest);
    t.boxes_by_type[type].push_back(std::to_string(frame) + rest);
  }
  return t;
}

TEST(MultiClassCliTest, EachClassIsTrackedAndEvaluatedApart) {
  testing::TempDir tmp;
  for (int which : {0, 1, 2}) WriteScene(tmp.File("scene" + std::to_string(which)), which);
  const std::string both = tmp.File("scene0");
  std::string out;
  for (int which : {0, 1, 2}) {
    const std::string d = tmp.File("scene" + std::to_string(which));
    ASSERT_EQ(testing::RunBinary("track --preset ab3dmot --det ego=" + d + "/det --seqmap " + d +
                                     "/seqmap.txt --out " + d + "/results",
                                 &out),
              0)
        << out;
  }
  const Tracks mixed = ReadTracks(both + "/results/0000.txt");
  ASSERT_GE(mixed.types.size(), 6u);
  for (const auto& [id, types] : mixed.types) {
    EXPECT_EQ(types.size(), 1u) << "track " << id << " has " << types.size() << " classes";
  }
  // Each class's boxes, frame by frame, as when that class is alone in the detections.
  const Tracks peds = ReadTracks(tmp.File("scene1") + "/results/0000.txt");
  const Tracks cars = ReadTracks(tmp.File("scene2") + "/results/0000.txt");
  EXPECT_EQ(mixed.boxes_by_type.at("Pedestrian"), peds.boxes_by_type.at("Pedestrian"));
  EXPECT_EQ(mixed.boxes_by_type.at("Car"), cars.boxes_by_type.at("Car"));

  // Evaluation: both classes present, each, and their mean at the top level.
  auto eval = [&](const std::string& results, const std::string& extra) {
    std::string text;
    EXPECT_EQ(support::Shell(testing::BinPath("cdkf") + " eval --labels " + both +
                                 "/label --seqmap " + both + "/seqmap.txt --results " + results +
                                 " --json " + extra + " 2>/dev/null",
                             &text),
              0)
        << text;
    return nlohmann::json::parse(text, nullptr, false);
  };
  // The metrics of eval --json (schema/json/eval.schema.json), and each class's.
  auto m = [](const nlohmann::json& j) { return j["metrics"]; };
  const nlohmann::json all = eval(both + "/results", "");
  ASSERT_TRUE(all.is_object());
  EXPECT_EQ(all["class"], "car,pedestrian");
  ASSERT_TRUE(all["classes"].contains("car") && all["classes"].contains("pedestrian"));
  const nlohmann::json car = eval(both + "/results", "--class car");
  const nlohmann::json ped = eval(both + "/results", "--class pedestrian");
  EXPECT_EQ(car["class"], "car");
  EXPECT_FALSE(car.contains("classes"));
  for (const char* k : {"samota", "amota", "mota", "ids", "tp", "fp", "fn"}) {
    EXPECT_EQ(all["classes"]["car"]["metrics"][k], m(car)[k]) << k;
    EXPECT_EQ(all["classes"]["pedestrian"]["metrics"][k], m(ped)[k]) << k;
  }
  EXPECT_EQ(m(all)["tp"], m(car)["tp"].get<int>() + m(ped)["tp"].get<int>());
  EXPECT_NEAR(m(all)["samota"].get<double>(),
              (m(car)["samota"].get<double>() + m(ped)["samota"].get<double>()) / 2, 0.005 + 1e-9);
  EXPECT_GT(m(car)["samota"].get<double>(), 50.0) << "the scene is easy: " << car.dump();
  EXPECT_GT(m(ped)["samota"].get<double>(), 50.0) << "the scene is easy: " << ped.dump();
  // The per-class evaluation equals that of the class tracked alone.
  const nlohmann::json ped_alone = eval(tmp.File("scene1") + "/results", "--class pedestrian");
  EXPECT_EQ(m(ped)["samota"], m(ped_alone)["samota"]);
  EXPECT_EQ(m(ped)["ids"], m(ped_alone)["ids"]);
  // A class without ground truth is not evaluated (exit 2), not scored zero.
  EXPECT_EQ(testing::RunBinary("eval --labels " + both + "/label --seqmap " + both +
                                   "/seqmap.txt --results " + both + "/results --class cyclist",
                               &out),
            2);
  EXPECT_NE(out.find("no ground-truth box of class cyclist"), std::string::npos) << out;
}

// The service tracks each class apart too, and its stored evaluation has each class (under
// "classes") and their mean, each equal to the offline cdkf track + cdkf eval --class.
TEST(MultiClassCliTest, TheServiceTracksAndEvaluatesEachClass) {
  testing::TempDir tmp;
  const std::string d = tmp.File("scene");
  WriteScene(d, 0);
  std::string out;
  ASSERT_EQ(testing::RunBinary("track --preset cdkf --det ego=" + d + "/det --seqmap " + d +
                                   "/seqmap.txt --out " + d + "/results",
                               &out),
            0)
      << out;
  const std::string partition = "cdkf-multi-class-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " submit --preset cdkf --det ego=" + d +
                               "/det --labels " + d + "/label --seqmap " + d +
                               "/seqmap.txt --name classes --json --timeout 10000 --partition " +
                               partition + " 2>/dev/null",
                           &out),
            0)
      << out;
  const nlohmann::json e = nlohmann::json::parse(out, nullptr, false)["evaluation"];
  ASSERT_TRUE(e.is_object()) << out;
  EXPECT_EQ(e["class"], "car,pedestrian");
  for (const char* c : {"car", "pedestrian"}) {
    std::string text;
    ASSERT_EQ(support::Shell(testing::BinPath("cdkf") + " eval --labels " + d + "/label --seqmap " +
                                 d + "/seqmap.txt --results " + d +
                                 "/results --protocol 3d --json --class " + c + " 2>/dev/null",
                             &text),
              0);
    const nlohmann::json offline = nlohmann::json::parse(text)["metrics"];
    for (const char* k : {"samota", "amota", "amotp", "mota", "ids", "tp", "fp", "fn"}) {
      EXPECT_EQ(e["classes"][c]["overall"]["3d"][k], offline[k]) << c << " " << k;
    }
  }
  EXPECT_EQ(e["overall"]["3d"]["tp"],
            e["classes"]["car"]["overall"]["3d"]["tp"].get<int>() +
                e["classes"]["pedestrian"]["overall"]["3d"]["tp"].get<int>());
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
