// The scene generator: physics (no overlaps, speed and acceleration bounds, motion that is not
// constant-velocity), sensing (occluded cars are never detected; visibility agrees with an
// independent ray cast), the pose-error statistics, determinism, the committed sample, and the
// writer/reader round trip.
#include "cdkf/dataset/scene_sim.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include "cdkf/dataset/det_math.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/scene_writer.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/geometry/iou.h"
#include "test_env.h"

namespace cdkf::dataset {
namespace {

namespace fs = std::filesystem;

SimOptions Options(const std::string& profile, int frames, int agents, uint64_t seed) {
  SimOptions o;
  o.sequences = 3;
  o.frames = frames;
  o.agents = agents;
  o.seed = seed;
  o.profile_name = profile;
  Result<SimProfile> p = ProfileByName(profile);
  EXPECT_TRUE(p.ok());
  o.profile = *p;
  return o;
}

SimSequence Simulate(const SimOptions& o, int index) {
  Result<SimSequence> s = SimulateSequence(o, index);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? *s : SimSequence{};
}

Box3D Footprint(const SimCar& c) { return Box3D{c.x, 0.0, c.y, c.l, c.w, 1.0, -c.yaw}; }

std::string Describe(const SimCar& c) {
  std::ostringstream s;
  s << "car " << c.id << " at (" << c.x << ", " << c.y << ") yaw " << c.yaw << " v " << c.v << " a "
    << c.a << " size " << c.l << " x " << c.w << (c.parked ? " parked" : "");
  return s.str();
}

// Every profile and every layout (sequence index 0, 1, 2 = straight, curve, intersection).
class SceneSimPhysicsTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SceneSimPhysicsTest, NoTwoCarsEverOverlap) {
  const SimOptions o = Options(GetParam(), 300, 3, 11);
  for (int q = 0; q < 3; ++q) {
    const SimSequence s = Simulate(o, q);
    for (size_t f = 0; f < s.frames.size(); ++f) {
      const auto& cars = s.frames[f].cars;
      for (size_t i = 0; i < cars.size(); ++i)
        for (size_t j = i + 1; j < cars.size(); ++j) {
          ASSERT_EQ(FootprintIntersectionArea(Footprint(cars[i]), Footprint(cars[j])), 0.0)
              << s.layout << " frame " << f << "\n  " << Describe(cars[i]) << "\n  "
              << Describe(cars[j]);
        }
    }
  }
}

TEST_P(SceneSimPhysicsTest, SpeedsAccelerationsAndDisplacementsAreConsistent) {
  const SimOptions o = Options(GetParam(), 300, 2, 5);
  const SimProfile& p = o.profile;
  int64_t steps = 0, reverted = 0;
  for (int q = 0; q < 3; ++q) {
    const SimSequence s = Simulate(o, q);
    for (size_t f = 1; f < s.frames.size(); ++f) {
      std::map<int, const SimCar*> prev;
      for (const SimCar& c : s.frames[f - 1].cars) prev[c.id] = &c;
      for (const SimCar& c : s.frames[f].cars) {
        ASSERT_GE(c.v, 0.0) << Describe(c);
        ASSERT_LE(c.v, p.speed_max + 0.5) << Describe(c);
        const auto it = prev.find(c.id);
        if (it == prev.end()) continue;  // a new car this frame
        ++steps;
        if (c.reverted) {
          ++reverted;
          continue;
        }
        ASSERT_GE(c.a, -p.brake_max - 1e-9) << s.layout << " frame " << f << " " << Describe(c);
        ASSERT_LE(c.a, p.accel_max + 1e-9) << s.layout << " frame " << f << " " << Describe(c);
        // The displacement matches the mean speed of the step (no jumps); lateral drift of a
        // lane change and the lane offset on curves allow a little slack.
        const SimCar& b = *it->second;
        const double moved = std::hypot(c.x - b.x, c.y - b.y);
        ASSERT_NEAR(moved, 0.05 * (b.v + c.v), 0.03 + 0.06 * 0.05 * (b.v + c.v))
            << s.layout << " frame " << f << " " << Describe(c);
      }
    }
  }
  // Undone steps (the last-resort overlap guard) are rare.
  EXPECT_LT(static_cast<double>(reverted), 0.002 * static_cast<double>(steps))
      << reverted << " of " << steps;
}

INSTANTIATE_TEST_SUITE_P(Profiles, SceneSimPhysicsTest,
                         ::testing::Values("v2v4real", "easy", "hard"));

TEST(SceneSimTest, MotionIsNotConstantVelocity) {
  const SimOptions o = Options("v2v4real", 400, 2, 3);
  int stops = 0, restarts = 0, lane_changes_or_turns = 0;
  double max_accel = 0, max_brake = 0;
  for (int q = 0; q < 3; ++q) {
    const SimSequence s = Simulate(o, q);
    std::map<int, std::vector<const SimCar*>> track;
    for (const SimFrame& f : s.frames)
      for (const SimCar& c : f.cars)
        if (!c.parked) track[c.id].push_back(&c);
    for (const auto& [id, t] : track) {
      bool moving = false, stopped = false;
      double yaw_change = 0;
      for (size_t i = 1; i < t.size(); ++i) {
        max_accel = std::max(max_accel, t[i]->a);
        max_brake = std::min(max_brake, t[i]->a);
        if (t[i]->v > 1.0) {
          if (stopped) ++restarts;
          moving = true;
          stopped = false;
        } else if (moving && t[i]->v < 0.05) {
          ++stops;
          moving = false;
          stopped = true;
        }
        yaw_change = std::max(yaw_change, std::abs(DetWrapAngle(t[i]->yaw - t[0]->yaw)));
      }
      if (yaw_change > 0.02) ++lane_changes_or_turns;
    }
  }
  EXPECT_GT(stops, 3);
  EXPECT_GT(restarts, 2);
  EXPECT_GT(lane_changes_or_turns, 10);
  EXPECT_GT(max_accel, 1.0);
  EXPECT_LT(max_brake, -1.5);
}

TEST(SceneSimTest, OccludedOrOutOfRangeCarsAreNeverDetected) {
  const SimOptions o = Options("hard", 150, 3, 21);
  int64_t detected = 0, hidden = 0;
  for (int q = 0; q < 3; ++q) {
    const SimSequence s = Simulate(o, q);
    for (const SimFrame& f : s.frames) {
      std::map<int, size_t> index;
      for (size_t k = 0; k < f.cars.size(); ++k) index[f.cars[k].id] = k;
      for (int a = 0; a < o.agents; ++a) {
        for (size_t k = 0; k < f.cars.size(); ++k)
          if (f.visibility[a][k] < o.profile.min_visibility) ++hidden;
        for (const SimDetection& d : f.detections_local[a]) {
          if (d.gt_id < 0) continue;
          ++detected;
          const size_t k = index.at(d.gt_id);
          ASSERT_GE(f.visibility[a][k], o.profile.min_visibility) << "agent " << a;
          ASSERT_LE(d.range, o.profile.lidar_range);
          ASSERT_NE(f.cars[k].agent, a) << "an agent detected itself";
        }
      }
    }
  }
  EXPECT_GT(detected, 1000);
  EXPECT_GT(hidden, 1000) << "the hard profile should hide many cars";
}

// Visible fraction by brute force: rays spread over the target's angular extent, blocked when a
// nearer car's footprint is hit first (segment-rectangle test written from box.h's definition).
double RayHitDistance(double dx, double dy, const SimCar& c, double ox, double oy, double oyaw) {
  // Car footprint in the sensor frame: centre (cx, cy), heading (car yaw - sensor yaw).
  double s = std::sin(oyaw), co = std::cos(oyaw);
  const double rx = c.x - ox, ry = c.y - oy;
  const double cx = co * rx + s * ry, cy = -s * rx + co * ry;
  const double h = c.yaw - oyaw;
  const double hs = std::sin(h), hc = std::cos(h);
  // Ray p(t) = t (dx, dy) in the car's frame: slab test against |u| <= l/2, |v| <= w/2.
  const double px = -(hc * cx + hs * cy), py = -(-hs * cx + hc * cy);
  const double ux = hc * dx + hs * dy, uy = -hs * dx + hc * dy;
  double t0 = 0, t1 = 1e9;
  for (const auto& [p0, u, half] : {std::tuple{px, ux, c.l / 2}, std::tuple{py, uy, c.w / 2}}) {
    if (std::abs(u) < 1e-12) {
      if (std::abs(p0) > half) return -1;
      continue;
    }
    double a = (-half - p0) / u, b = (half - p0) / u;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1 ? t0 : -1;
}

TEST(SceneSimTest, VisibilityAgreesWithAnIndependentRayCast) {
  const SimOptions o = Options("v2v4real", 40, 2, 9);
  double total_error = 0, worst = 0;
  int n = 0;
  for (int q = 0; q < 3; ++q) {
    const SimSequence s = Simulate(o, q);
    for (size_t fi = 0; fi < s.frames.size(); fi += 10) {
      const SimFrame& f = s.frames[fi];
      for (int a = 0; a < o.agents; ++a) {
        const SimCar* me = nullptr;
        for (const SimCar& c : f.cars)
          if (c.agent == a) me = &c;
        ASSERT_NE(me, nullptr);
        for (size_t k = 0; k < f.cars.size(); ++k) {
          const SimCar& t = f.cars[k];
          if (t.agent == a) continue;
          const double range = std::hypot(t.x - me->x, t.y - me->y);
          if (range > o.profile.lidar_range || range < 5) continue;
          // Angular extent of the target from corner bearings in the sensor frame.
          double lo = 1e9, hi = -1e9;
          const double base = std::atan2(t.y - me->y, t.x - me->x) - me->yaw;
          for (int sx : {-1, 1})
            for (int sy : {-1, 1}) {
              const double wx =
                  t.x + std::cos(t.yaw) * sx * t.l / 2 - std::sin(t.yaw) * sy * t.w / 2;
              const double wy =
                  t.y + std::sin(t.yaw) * sx * t.l / 2 + std::cos(t.yaw) * sy * t.w / 2;
              const double b =
                  std::remainder(std::atan2(wy - me->y, wx - me->x) - me->yaw - base, 2 * M_PI);
              lo = std::min(lo, b);
              hi = std::max(hi, b);
            }
          int visible = 0;
          constexpr int kRays = 200;
          for (int r = 0; r < kRays; ++r) {
            const double ang = base + lo + (hi - lo) * (r + 0.5) / kRays;
            const double dx = std::cos(ang), dy = std::sin(ang);
            const double hit = RayHitDistance(dx, dy, t, me->x, me->y, me->yaw);
            if (hit < 0) continue;
            bool blocked = false;
            for (size_t j = 0; j < f.cars.size() && !blocked; ++j) {
              if (j == k || f.cars[j].agent == a) continue;
              const double d = RayHitDistance(dx, dy, f.cars[j], me->x, me->y, me->yaw);
              blocked = d >= 0 && d < hit;
            }
            if (!blocked) ++visible;
          }
          const double brute = static_cast<double>(visible) / kRays;
          const double err = std::abs(brute - f.visibility[a][k]);
          total_error += err;
          worst = std::max(worst, err);
          ++n;
        }
      }
    }
  }
  ASSERT_GT(n, 200);
  // The generator orders occluders by centre range, which is approximate for cars side by side.
  EXPECT_LT(total_error / n, 0.05) << "mean |error| over " << n << " cars, worst " << worst;
}

TEST(SceneSimTest, ReportedPoseErrorHasTheConfiguredStatistics) {
  SimOptions o = Options("v2v4real", 2000, 2, 17);
  o.profile.pose_sigma_xy = 0.4;
  o.profile.pose_sigma_yaw = 0.01;
  o.profile.pose_correlation = 0.5;
  std::vector<double> ex, ey, eyaw;
  for (int q = 0; q < 3; ++q) {
    const SimSequence s = Simulate(o, q);
    for (const SimFrame& f : s.frames) {
      // The ego's reported pose is exact.
      EXPECT_EQ(f.ego_T_agent_reported[0].x, f.ego_T_agent_true[0].x);
      const Rigid2 err = f.ego_T_agent_true[1].Inverse().Compose(f.ego_T_agent_reported[1]);
      ex.push_back(err.x);
      ey.push_back(err.y);
      eyaw.push_back(err.yaw);
    }
  }
  auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  };
  auto stddev = [&](const std::vector<double>& v) {
    const double m = mean(v);
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size()));
  };
  auto lag1 = [&](const std::vector<double>& v) {
    const double m = mean(v);
    double num = 0, den = 0;
    for (size_t i = 1; i < v.size(); ++i) num += (v[i] - m) * (v[i - 1] - m);
    for (double x : v) den += (x - m) * (x - m);
    return num / den;
  };
  // 6,000 frames with correlation 0.5: about 2,000 effective samples, so ~3% on a std dev.
  EXPECT_NEAR(stddev(ex), 0.4, 0.04);
  EXPECT_NEAR(stddev(ey), 0.4, 0.04);
  EXPECT_NEAR(stddev(eyaw), 0.01, 0.001);
  EXPECT_NEAR(mean(ex), 0.0, 0.04);
  EXPECT_NEAR(mean(eyaw), 0.0, 0.001);
  EXPECT_NEAR(lag1(ex), 0.5, 0.06);
}

TEST(SceneSimTest, SameSeedSameSceneDifferentSeedDifferentScene) {
  const SimOptions a = Options("v2v4real", 60, 2, 5);
  const SimSequence s1 = Simulate(a, 1), s2 = Simulate(a, 1);
  ASSERT_EQ(s1.frames.size(), s2.frames.size());
  for (size_t f = 0; f < s1.frames.size(); ++f) {
    ASSERT_EQ(s1.frames[f].labels.size(), s2.frames[f].labels.size());
    for (size_t i = 0; i < s1.frames[f].labels.size(); ++i)
      ASSERT_EQ(s1.frames[f].labels[i].box, s2.frames[f].labels[i].box);
  }
  const SimSequence s3 = Simulate(Options("v2v4real", 60, 2, 6), 1);
  EXPECT_NE(s1.frames.back().cars.front().x, s3.frames.back().cars.front().x);
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// data/sample is the generator's own output: regenerating it must give the same bytes.
TEST(SceneSimTest, CommittedSampleRegeneratesByteForByte) {
  const fs::path sample = CDKF_SAMPLE_DIR;
  ASSERT_TRUE(fs::exists(sample / "scene.json")) << sample;
  SimOptions o = Options("v2v4real", 40, 2, 7);  // as written in data/README.md
  o.sequences = 3;
  testing::TempDir tmp;
  std::vector<SimSequence> seqs;
  for (int q = 0; q < o.sequences; ++q) {
    SimSequence s = Simulate(o, q);
    ASSERT_TRUE(WriteSimSequence(tmp.path(), o, s).ok());
    seqs.push_back(std::move(s));
  }
  ASSERT_TRUE(WriteSimIndex(tmp.path(), o, seqs).ok());
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(sample)) {
    if (!e.is_regular_file() || e.path().filename() == "README.md") continue;
    const fs::path rel = fs::relative(e.path(), sample);
    ASSERT_TRUE(fs::exists(fs::path(tmp.path()) / rel)) << rel;
    const std::string want = ReadFile(e.path()), got = ReadFile(fs::path(tmp.path()) / rel);
    if (want != got) {
      size_t line = 1, i = 0;
      for (; i < std::min(want.size(), got.size()) && want[i] == got[i]; ++i)
        line += want[i] == '\n';
      FAIL() << rel << " differs from line " << line
             << ": regenerate data/sample (see data/README.md) if the generator changed on purpose";
    }
    ++files;
  }
  int generated = 0;
  for (const auto& e : fs::recursive_directory_iterator(tmp.path()))
    if (e.is_regular_file()) ++generated;
  EXPECT_EQ(files, generated);
  EXPECT_EQ(files, 2 + 3 * (1 + 3 * 2));  // seqmap, scene.json; per sequence label + 3 x 2 agents
}

TEST(SceneSimTest, WrittenFilesReadBackAndPosesReproduceTheProjection) {
  const SimOptions o = Options("v2v4real", 30, 3, 4);
  const SimSequence s = Simulate(o, 0);
  testing::TempDir tmp;
  ASSERT_TRUE(WriteSimSequence(tmp.path(), o, s).ok());
  ASSERT_TRUE(WriteSimIndex(tmp.path(), o, {s}).ok());
  auto seqmap = ReadSeqmap(tmp.File("seqmap.txt"));
  ASSERT_TRUE(seqmap.ok()) << seqmap.status().ToString();
  ASSERT_EQ(seqmap->size(), 1u);
  EXPECT_EQ((*seqmap)[0].num_frames(), 30);
  auto labels = ReadTrackingFile(tmp.File("label/0000.txt"), TrackingFileKind::kLabels);
  ASSERT_TRUE(labels.ok()) << labels.status().ToString();
  size_t n_labels = 0;
  for (const SimFrame& f : s.frames) n_labels += f.labels.size();
  ASSERT_EQ(labels->size(), n_labels);
  EXPECT_NEAR((*labels)[0].box.x, s.frames[0].labels[0].box.x, 1e-4);
  for (int a = 0; a < o.agents; ++a) {
    const std::string name = AgentName(a);
    auto ego = ReadDetections(tmp.File("detection/" + name + "/0000.txt"));
    auto local = ReadDetections(tmp.File("detection_local/" + name + "/0000.txt"));
    ASSERT_TRUE(ego.ok() && local.ok());
    ASSERT_EQ(ego->size(), local->size());
    auto pose_lines = ReadLines(tmp.File("pose/" + name + "/0000.txt"));
    ASSERT_TRUE(pose_lines.ok());
    ASSERT_EQ(pose_lines->size(), 30u);
    std::vector<std::vector<double>> reported(30);
    for (size_t f = 0; f < 30; ++f) {
      const auto fields = SplitFields((*pose_lines)[f], ' ');
      ASSERT_EQ(fields.size(), 33u);
      for (int k = 1; k <= 16; ++k) reported[f].push_back(std::stod(std::string(fields[k])));
    }
    for (size_t i = 0; i < ego->size(); ++i) {
      const auto& m = reported[(*local)[i].frame];
      const Box3D& l = (*local)[i].detection.box;
      const Box3D& e = (*ego)[i].detection.box;
      ASSERT_NEAR(m[0] * l.x + m[1] * l.z + m[3], e.x, 2e-3) << name << " detection " << i;
      ASSERT_NEAR(m[4] * l.x + m[5] * l.z + m[7], e.z, 2e-3) << name << " detection " << i;
      ASSERT_NEAR(l.y, e.y, 1e-9);
    }
  }
}

TEST(SceneSimTest, BadOptionsNameTheField) {
  SimOptions o = Options("v2v4real", 10, 2, 1);
  o.agents = 0;
  Status st = ValidateSimOptions(o);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("agents"), std::string::npos) << st.message();
  o = Options("v2v4real", 10, 2, 1);
  o.profile.pose_correlation = 1.0;
  st = ValidateSimOptions(o);
  EXPECT_NE(st.message().find("pose_correlation"), std::string::npos) << st.message();
  EXPECT_FALSE(SimulateSequence(o, 0).ok());
  EXPECT_FALSE(ProfileByName("nope").ok());
}

}  // namespace
}  // namespace cdkf::dataset
