// LatencyCompensator alone (late boxes brought to the frame's time by their source track's
// velocity, errors grown with age) and in the pipeline (in-time frames unchanged bit for bit, a
// late agent's car tracked where it is now, not where it was).
#include "cdkf/tracker/latency_compensation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::tracker {
namespace {

constexpr double kPeriod = 0.1;  // [s]

Detection Car(double x, double z, double score = 0.9) {
  Detection d;
  d.box = Box3D{x, -1.0, z, 4.5, 1.9, 1.6, 0.0};
  d.score = score;
  return d;
}

// Where a car starting at (x0, z0) with velocity (vx, vz) [m/s] is at frame f.
struct Mover {
  double x0, z0, vx, vz;
  Detection At(int f) const { return Car(x0 + vx * f * kPeriod, z0 + vz * f * kPeriod); }
};

std::vector<Detection*> Pointers(std::vector<Detection>& boxes) {
  std::vector<Detection*> p;
  for (Detection& d : boxes) p.push_back(&d);
  return p;
}

LatencyParams On() {
  LatencyParams p;
  p.compensation = true;
  p.frame_period = kPeriod;
  return p;
}

TEST(LatencyCompensatorTest, BoxesInTimeAreNotTouched) {
  LatencyCompensator c(On());
  for (int f = 0; f < 5; ++f) {
    c.BeginFrame();
    std::vector<Detection> boxes = {Car(1.0 + f, 2.0)};
    boxes[0].sigma.setConstant(0.3);
    const Detection before = boxes[0];
    c.Compensate(1, 0.0, Pointers(boxes));
    EXPECT_EQ(boxes[0].box, before.box);
    EXPECT_EQ(boxes[0].sigma, before.sigma);
  }
  EXPECT_EQ(c.num_source_tracks(1), 0);
}

TEST(LatencyCompensatorTest, ALateCarIsMovedToWhereItIsNow) {
  // Two cars, one overtaking toward +z, one oncoming, seen by agent 1 two frames late.
  const Mover a{3.0, 10.0, 0.5, 12.0}, b{-3.5, 40.0, 0.0, -20.0};
  LatencyCompensator c(On());
  const int k = 2;
  for (int f = 0; f < 12; ++f) {
    c.BeginFrame();
    if (f < k) continue;
    std::vector<Detection> boxes = {a.At(f - k), b.At(f - k)};
    c.Compensate(1, k * kPeriod, Pointers(boxes));
    if (f == k) {  // the first capture: no velocity yet, left where it was captured
      EXPECT_DOUBLE_EQ(boxes[0].box.z, a.At(f - k).box.z);
      continue;
    }
    EXPECT_NEAR(boxes[0].box.x, a.At(f).box.x, 1e-9) << f;
    EXPECT_NEAR(boxes[0].box.z, a.At(f).box.z, 1e-9) << f;
    EXPECT_NEAR(boxes[1].box.z, b.At(f).box.z, 1e-9) << f;
    EXPECT_EQ(boxes[0].box.y, -1.0);  // only the ground plane moves
  }
  EXPECT_EQ(c.num_source_tracks(1), 2);
}

TEST(LatencyCompensatorTest, ACaptureDeliveredAgainMovesFurtherAndAnOlderOneByItsNeighbour) {
  const Mover a{0.0, 10.0, 0.0, 10.0};
  LatencyCompensator c(On());
  for (int f = 0; f < 5; ++f) {  // frames 0-4 get captures f - 1 (age 0.1 s)
    c.BeginFrame();
    if (f == 0) continue;
    std::vector<Detection> boxes = {a.At(f - 1)};
    c.Compensate(1, kPeriod, Pointers(boxes));
  }
  c.BeginFrame();  // frame 5: nothing newer arrived, capture 3 again (age 0.2 s)
  std::vector<Detection> again = {a.At(3)};
  c.Compensate(1, 2 * kPeriod, Pointers(again));
  EXPECT_NEAR(again[0].box.z, a.At(5).box.z, 1e-9);
  c.BeginFrame();  // frame 6: capture 2 arrives after capture 3 (out of order, age 0.4 s)
  std::vector<Detection> older = {a.At(2)};
  c.Compensate(1, 4 * kPeriod, Pointers(older));
  EXPECT_NEAR(older[0].box.z, a.At(6).box.z, 1e-9);
}

TEST(LatencyCompensatorTest, ErrorsGrowWithAgeAndUnknownErrorsStayUnknown) {
  LatencyParams p = On();
  p.sigma_growth = 2.0;
  LatencyCompensator c(p);
  c.BeginFrame();
  std::vector<Detection> boxes = {Car(0, 10), Car(5, 10)};
  boxes[0].sigma.setConstant(0.3);
  c.Compensate(1, 0.2, Pointers(boxes));
  for (int k : {kErrX, kErrY, kErrZ}) EXPECT_DOUBLE_EQ(boxes[0].sigma[k], std::hypot(0.3, 0.4));
  EXPECT_DOUBLE_EQ(boxes[0].sigma[kErrYaw], 0.3);
  EXPECT_TRUE((boxes[1].sigma.array() == 0).all());
}

TEST(LatencyCompensatorTest, ASourceTrackNotSeenForLongIsForgotten) {
  LatencyParams p = On();
  p.forget_after = 0.25;
  LatencyCompensator c(p);
  const Mover a{0.0, 10.0, 0.0, 10.0};
  for (int f = 0; f < 4; ++f) {
    c.BeginFrame();
    std::vector<Detection> boxes = {a.At(f)};
    c.Compensate(1, kPeriod, Pointers(boxes));
  }
  EXPECT_EQ(c.num_source_tracks(1), 1);
  for (int f = 4; f < 8; ++f) {
    c.BeginFrame();
    std::vector<Detection> none;
    c.Compensate(1, kPeriod, Pointers(none));
  }
  EXPECT_EQ(c.num_source_tracks(1), 0);
}

TEST(LatencyCompensatorTest, WithTrackMotionABoxMatchedToATrackMovesWithTheTrack) {
  // The tracker says a car moves at (0, 1) m per frame; the late agent's own boxes of it (its
  // source track) say 5 m/s. A second late box far from every track keeps its source track's.
  LatencyParams p = On();
  p.track_motion = true;
  p.track_gate = 1.0;
  LatencyCompensator c(p);
  const Mover own{0.0, 10.0, 0.0, 5.0}, far{30.0, 10.0, 0.0, 5.0};
  for (int f = 0; f < 4; ++f) {
    // After frame f - 1 the track was at the late box's position (captured at f - 2) + 1 m.
    TrackKinematics t;
    t.position = {0.0, -1.0, own.At(f - 2).box.z + 1.0};
    t.velocity = {0.0, 0.0, 1.0};
    t.has_velocity = true;
    c.BeginFrame({t});
    std::vector<Detection> boxes = {own.At(f - 2), far.At(f - 2)};
    c.Compensate(1, 2 * kPeriod, Pointers(boxes));
    EXPECT_NEAR(boxes[0].box.z, own.At(f - 2).box.z + 2.0, 1e-9) << f;   // 2 frames x 1 m
    if (f > 0) EXPECT_NEAR(boxes[1].box.z, far.At(f).box.z, 1e-9) << f;  // its own 5 m/s
  }
  // A track without a velocity, or too far from the box at its capture, is not used.
  TrackKinematics young;
  young.position = {0.0, -1.0, own.At(2).box.z};
  c.BeginFrame({young});
  std::vector<Detection> boxes = {own.At(2)};
  c.Compensate(1, 2 * kPeriod, Pointers(boxes));
  EXPECT_NEAR(boxes[0].box.z, own.At(4).box.z, 1e-9);  // the source track's 5 m/s
}

TEST(Ab3dmotKinematicsTest, EachTrackReportsWhereItIsAndHowItMoves) {
  Ab3dmotParams p;  // the constant-velocity filter
  Ab3dmotTracker tracker(p);
  std::vector<TrackKinematics> k;
  tracker.Kinematics(&k);
  EXPECT_TRUE(k.empty());
  const Mover a{0.0, 10.0, 0.0, 10.0};
  tracker.Step({a.At(0)});
  tracker.Kinematics(&k);
  ASSERT_EQ(k.size(), 1u);
  EXPECT_FALSE(k[0].has_velocity);  // seen once
  for (int f = 1; f < 10; ++f) tracker.Step({a.At(f)});
  tracker.Kinematics(&k);
  ASSERT_EQ(k.size(), 1u);
  EXPECT_TRUE(k[0].has_velocity);
  EXPECT_NEAR(k[0].position.z(), a.At(9).box.z, 0.05);
  EXPECT_NEAR(k[0].velocity.z(), 1.0, 0.05);  // [m/frame]
}

// ---------------------------------------------------------------------------------------------
// In the pipeline.

CdkfParams Params(bool compensation) {
  CdkfParams p;
  p.tracker = Ab3dmotPreset();
  p.latency = On();
  p.latency.compensation = compensation;
  return p;
}

TEST(LatencyInPipelineTest, InTimeFramesGiveTheSameTracksBitForBit) {
  // Ego and agent 1 see three moving cars with some noise: with every age 0, compensation on is
  // the pipeline without it, output for output.
  const std::vector<Mover> cars = {{3, 10, 1, 12}, {-3.5, 40, 0, -20}, {8, 25, 0.2, 5}};
  AgentFrames scene(2, std::vector<std::vector<Detection>>(30));
  for (int f = 0; f < 30; ++f) {
    for (size_t i = 0; i < cars.size(); ++i) {
      Detection d = cars[i].At(f);
      scene[0][f].push_back(d);
      d.box.x += 0.1 * std::sin(f + i);
      d.box.z += 0.1 * std::cos(f * 3 + i);
      scene[1][f].push_back(d);
    }
  }
  int id_a = 1, id_b = 1;
  const AgentAges zero(2, std::vector<double>(30, 0.0));
  const auto without = TrackSequence(Params(false), scene, &id_a);
  const auto with = TrackSequence(Params(true), scene, zero, &id_b);
  ASSERT_EQ(without.size(), with.size());
  for (size_t f = 0; f < with.size(); ++f) {
    ASSERT_EQ(with[f].size(), without[f].size()) << f;
    for (size_t t = 0; t < with[f].size(); ++t) {
      EXPECT_EQ(with[f][t].id, without[f][t].id);
      EXPECT_EQ(with[f][t].box, without[f][t].box);
      EXPECT_EQ(with[f][t].info.score, without[f][t].info.score);
    }
  }
  EXPECT_EQ(id_a, id_b);
}

// The largest ground-plane distance between the car's track and where the car is, over the
// frames after the warm-up.
double WorstError(const std::vector<std::vector<TrackOutput>>& tracks, const Mover& car, int from) {
  double worst = 0;
  for (int f = from; f < static_cast<int>(tracks.size()); ++f) {
    EXPECT_EQ(tracks[f].size(), 1u) << f;
    if (tracks[f].empty()) continue;
    const Box3D truth = car.At(f).box;
    worst = std::max(worst, std::hypot(tracks[f][0].box.x - truth.x, tracks[f][0].box.z - truth.z));
  }
  return worst;
}

TEST(LatencyInPipelineTest, ACarOnlyTheLateAgentSeesIsTrackedWhereItIsNow) {
  const Mover car{2.0, 15.0, 0.0, 15.0};  // 15 m/s away from the ego
  const int k = 3, n = 30;
  AgentFrames scene(2, std::vector<std::vector<Detection>>(n));
  AgentAges ages(2, std::vector<double>(n, 0.0));
  for (int f = k; f < n; ++f) {
    scene[1][f].push_back(car.At(f - k));  // capture f - k, delivered now
    ages[1][f] = k * kPeriod;
  }
  int id = 1;
  const double late = WorstError(TrackSequence(Params(false), scene, ages, &id), car, k + 8);
  const double compensated = WorstError(TrackSequence(Params(true), scene, ages, &id), car, k + 8);
  EXPECT_GT(late, 0.9 * 15.0 * k * kPeriod);  // 4.5 m behind
  EXPECT_LT(compensated, 0.05);
}

TEST(LatencyInPipelineTest, BoxesOlderThanMaxAgeAreNotUsed) {
  CdkfParams p = Params(true);
  p.latency.max_age = 0.25;
  AgentFrames scene(2, std::vector<std::vector<Detection>>(10));
  AgentAges ages(2, std::vector<double>(10, 0.0));
  for (int f = 0; f < 10; ++f) {
    scene[1][f].push_back(Car(0, 20));
    ages[1][f] = f < 5 ? 0.2 : 0.3;
  }
  int id = 1;
  const auto tracks = TrackSequence(p, scene, ages, &id);
  EXPECT_FALSE(tracks[4].empty());
  EXPECT_TRUE(tracks[9].empty());  // aged out once its boxes stopped counting
}

}  // namespace
}  // namespace cdkf::tracker
