// The stages of CdkfPipeline (projection, cross-agent matching, graph-Laplacian refinement,
// representative selection) one by one, and the pipeline end to end: equal to aggregated AB3DMOT
// with every stage off, track continuity over occlusion gaps, wavelet refinement and
// deduplication of boxes that several agents report.
#include "cdkf/tracker/cdkf_pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <tuple>

#include "cdkf/geometry/ciou.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::tracker {
namespace {

constexpr double kPi = std::numbers::pi;

Detection Car(double x, double z, double yaw = 0.0, double score = 0.8) {
  Detection d;
  d.box = Box3D{x, -1.0, z, 4.0, 2.0, 1.5, yaw};
  d.score = score;
  return d;
}

FrameBox At(const Detection& det, int agent, int index) { return FrameBox{det, agent, index}; }

std::vector<int> Ids(const std::vector<TrackOutput>& out) {
  std::vector<int> ids;
  for (const auto& t : out) ids.push_back(t.id);
  return ids;
}

double CentreDistance(const Box3D& a, const Box3D& b) {
  return std::hypot(a.x - b.x, a.y - b.y, a.z - b.z);
}

// The preset graph-dbscan's parameters, written out (cdkf_core_tests cannot read presets).
CdkfParams GraphDbscanParams() {
  CdkfParams p;
  p.graph_fusion = true;
  p.cross_agent_ciou_threshold = 0.0;
  p.laplacian.edge_scale = 10.0;
  p.laplacian.cross_agent_factor = 1.0;
  p.laplacian.anchor_weight = 10.0;
  p.laplacian.regularization = 1.0;
  p.clustering = true;
  p.dbscan_eps = 1.0;
  p.dbscan_min_points = 1;
  p.confidence_boost = true;
  p.tracker = Ab3dmotPreset();
  p.tracker.affinity = Affinity::kCiou3d;
  p.tracker.giou_threshold = -0.2;
  return p;
}

std::set<int> DistinctIds(const std::vector<std::vector<TrackOutput>>& frames) {
  std::set<int> ids;
  for (const auto& f : frames)
    for (const auto& t : f) ids.insert(t.id);
  return ids;
}

// ---------------------------------------------------------------------------------------------
// PlanarTransform and ProjectToEgo

TEST(PlanarTransformTest, IdentityLeavesTheBoxUnchanged) {
  const Box3D b{1.5, -1.0, 2.5, 4.0, 2.0, 1.5, 0.3};
  EXPECT_EQ(PlanarTransform{}.Apply(b), b);
}

TEST(PlanarTransformTest, QuarterTurnRotatesXTowardZAndAddsToYaw) {
  const PlanarTransform t{0, 0, kPi / 2};
  const Box3D b{1.0, -1.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  const Box3D r = t.Apply(b);
  EXPECT_NEAR(r.x, 0.0, 1e-12);
  EXPECT_NEAR(r.z, 1.0, 1e-12);
  EXPECT_NEAR(r.yaw, kPi / 2, 1e-12);
  // Height and size are untouched.
  EXPECT_EQ(r.y, b.y);
  EXPECT_EQ(r.l, b.l);
  EXPECT_EQ(r.w, b.w);
  EXPECT_EQ(r.h, b.h);
  // The yaw is wrapped to [-pi, pi): 3.0 + pi/2 becomes 3.0 + pi/2 - 2 pi.
  Box3D c = b;
  c.yaw = 3.0;
  EXPECT_NEAR(t.Apply(c).yaw, 3.0 + kPi / 2 - 2 * kPi, 1e-12);
}

TEST(PlanarTransformTest, RotationThenTranslation) {
  const PlanarTransform t{10.0, -5.0, kPi / 2};
  const Box3D r = t.Apply(Box3D{2.0, -1.0, 3.0, 4.0, 2.0, 1.5, 0.0});
  // x' = cos x - sin z + tx = -3 + 10, z' = sin x + cos z + tz = 2 - 5.
  EXPECT_NEAR(r.x, 7.0, 1e-12);
  EXPECT_NEAR(r.z, -3.0, 1e-12);
}

TEST(ProjectToEgoTest, KeepsAgentAndIndexAndAppliesEachAgentsTransform) {
  std::vector<AgentFrame> frame(2);
  frame[0].detections = {Car(1, 2), Car(3, 4)};
  frame[1].detections = {Car(1, 0, 0.0, 0.5)};
  frame[1].ego_T_agent = PlanarTransform{5.0, 1.0, kPi / 2};
  const std::vector<FrameBox> boxes = ProjectToEgo(frame);
  ASSERT_EQ(boxes.size(), 3u);
  EXPECT_EQ(boxes[0].agent, 0);
  EXPECT_EQ(boxes[0].index, 0);
  EXPECT_EQ(boxes[0].det.box, frame[0].detections[0].box);
  EXPECT_EQ(boxes[1].agent, 0);
  EXPECT_EQ(boxes[1].index, 1);
  EXPECT_EQ(boxes[1].det.box, frame[0].detections[1].box);
  EXPECT_EQ(boxes[2].agent, 1);
  EXPECT_EQ(boxes[2].index, 0);
  EXPECT_NEAR(boxes[2].det.box.x, 5.0, 1e-12);
  EXPECT_NEAR(boxes[2].det.box.z, 2.0, 1e-12);
  EXPECT_NEAR(boxes[2].det.box.yaw, kPi / 2, 1e-12);
  EXPECT_EQ(boxes[2].det.score, 0.5);  // the info travels unchanged
}

TEST(ProjectToEgoTest, EmptyFrameGivesNoBoxes) {
  EXPECT_TRUE(ProjectToEgo({}).empty());
  EXPECT_TRUE(ProjectToEgo(std::vector<AgentFrame>(3)).empty());
}

// ---------------------------------------------------------------------------------------------
// MatchAcrossAgents

TEST(MatchAcrossAgentsTest, SharedCarsPairUpAndOthersStaySingletons) {
  // Agent 0 sees cars A, B, C and X; agent 1 sees A, B, C (0.3 m off) and Y.
  const std::vector<FrameBox> boxes = {
      At(Car(0, 10), 0, 0),    At(Car(10, 10), 0, 1),  At(Car(20, 10), 0, 2),
      At(Car(40, 0), 0, 3),    At(Car(0.3, 10), 1, 0), At(Car(10.3, 10), 1, 1),
      At(Car(20.3, 10), 1, 2), At(Car(-30, 0), 1, 3),
  };
  const auto groups = MatchAcrossAgents(boxes, 0.0);
  const std::vector<std::vector<int>> expected = {{0, 4}, {1, 5}, {2, 6}, {3}, {7}};
  EXPECT_EQ(groups, expected);
  // Every box in exactly one group.
  std::vector<int> count(boxes.size(), 0);
  for (const auto& g : groups)
    for (int i : g) ++count[i];
  for (size_t i = 0; i < boxes.size(); ++i) EXPECT_EQ(count[i], 1) << "box " << i;
}

TEST(MatchAcrossAgentsTest, FarPairIsNotMatched) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0), 0, 0), At(Car(10, 0), 1, 0)};
  EXPECT_LT(Ciou3d(boxes[0].det.box, boxes[1].det.box), 0.0);
  const std::vector<std::vector<int>> expected = {{0}, {1}};
  EXPECT_EQ(MatchAcrossAgents(boxes, 0.0), expected);
}

TEST(MatchAcrossAgentsTest, BoxesOfOneAgentAreNeverMatched) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0), 0, 0), At(Car(0.1, 0), 0, 1)};
  const std::vector<std::vector<int>> expected = {{0}, {1}};
  EXPECT_EQ(MatchAcrossAgents(boxes, 0.0), expected);
}

TEST(MatchAcrossAgentsTest, ThreeAgentsSeeingOneCarFormOneGroup) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0), 0, 0), At(Car(0.3, 0), 1, 0),
                                       At(Car(-0.2, 0.2), 2, 0)};
  const std::vector<std::vector<int>> expected = {{0, 1, 2}};
  EXPECT_EQ(MatchAcrossAgents(boxes, 0.0), expected);
}

TEST(MatchAcrossAgentsTest, PairIsMatchedExactlyWhenItsCiouReachesTheThreshold) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0), 0, 0), At(Car(1.5, 0.5), 1, 0)};
  const double ciou = Ciou3d(boxes[0].det.box, boxes[1].det.box);
  ASSERT_GT(ciou, -1.0);
  ASSERT_LT(ciou, 1.0);
  const std::vector<std::vector<int>> matched = {{0, 1}};
  const std::vector<std::vector<int>> unmatched = {{0}, {1}};
  EXPECT_EQ(MatchAcrossAgents(boxes, ciou - 1e-6), matched);
  EXPECT_EQ(MatchAcrossAgents(boxes, ciou), matched) << "the threshold is inclusive";
  EXPECT_EQ(MatchAcrossAgents(boxes, ciou + 1e-6), unmatched);
}

TEST(MatchAcrossAgentsTest, EmptyInput) { EXPECT_TRUE(MatchAcrossAgents({}, 0.0).empty()); }

// ---------------------------------------------------------------------------------------------
// SelectRepresentatives

TEST(SelectRepresentativesTest, ClusterKeepsTheMostConfidentBoxWithBoostedScore) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0, 0.1, 0.6), 0, 0),
                                       At(Car(0.5, 0, 0.2, 0.8), 1, 0)};
  const auto out = SelectRepresentatives(boxes, 1.0, 1, true);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].box, boxes[1].det.box);
  EXPECT_NEAR(out[0].score, 1 - (1 - 0.8) * (1 - 0.8), 1e-12);
  EXPECT_NEAR(out[0].score, 0.96, 1e-12);
}

TEST(SelectRepresentativesTest, WithoutBoostTheScoreStays) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0, 0.1, 0.6), 0, 0),
                                       At(Car(0.5, 0, 0.2, 0.8), 1, 0)};
  const auto out = SelectRepresentatives(boxes, 1.0, 1, false);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].box, boxes[1].det.box);
  EXPECT_EQ(out[0].score, 0.8);
}

TEST(SelectRepresentativesTest, LoneBoxKeepsItsScore) {
  const auto out = SelectRepresentatives({At(Car(3, 4, 0, 0.55), 0, 0)}, 1.0, 1, true);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].score, 0.55);
  EXPECT_EQ(out[0].box, Car(3, 4).box);
}

TEST(SelectRepresentativesTest, BoxesFartherThanEpsStaySeparate) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0, 0, 0.6), 0, 0), At(Car(1.5, 0, 0, 0.8), 1, 0)};
  const auto out = SelectRepresentatives(boxes, 1.0, 1, true);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].box, boxes[0].det.box);
  EXPECT_EQ(out[0].score, 0.6);
  EXPECT_EQ(out[1].box, boxes[1].det.box);
  EXPECT_EQ(out[1].score, 0.8);
}

TEST(SelectRepresentativesTest, EqualScoresKeepTheEarlierBox) {
  const std::vector<FrameBox> boxes = {At(Car(0, 0, 0.1, 0.7), 0, 0),
                                       At(Car(0.4, 0, 0.2, 0.7), 1, 0)};
  const auto out = SelectRepresentatives(boxes, 1.0, 1, true);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].box, boxes[0].det.box);
  EXPECT_NEAR(out[0].score, 0.91, 1e-12);
}

TEST(SelectRepresentativesTest, EmptyInput) {
  EXPECT_TRUE(SelectRepresentatives({}, 1.0, 1, true).empty());
}

// ---------------------------------------------------------------------------------------------
// RefineWithLaplacian (directly and inside the pipeline, clustering off so that the tracker's
// measurements are the refined boxes)

TEST(RefineWithLaplacianTest, WithoutCrossAgentMatchesBoxesAreUnchanged) {
  CdkfParams p = GraphDbscanParams();
  p.clustering = false;
  CdkfPipeline pipeline(p);
  std::vector<AgentFrame> frame(2);
  frame[0].detections = {Car(0, 0), Car(20, 5)};
  frame[1].detections = {Car(-15, 0), Car(40, -3)};
  pipeline.Step(frame);
  const auto& m = pipeline.last_measurements();
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[0].box, frame[0].detections[0].box);
  EXPECT_EQ(m[1].box, frame[0].detections[1].box);
  EXPECT_EQ(m[2].box, frame[1].detections[0].box);
  EXPECT_EQ(m[3].box, frame[1].detections[1].box);
}

TEST(RefineWithLaplacianTest, MatchedPairMovesCloserTogether) {
  const CdkfParams p = GraphDbscanParams();
  std::vector<FrameBox> boxes = {At(Car(0, 0), 0, 0), At(Car(0.6, 0), 1, 0)};
  const auto groups = MatchAcrossAgents(boxes, p.cross_agent_ciou_threshold);
  ASSERT_EQ(groups, (std::vector<std::vector<int>>{{0, 1}}));
  RefineWithLaplacian(groups, p.laplacian, &boxes);
  const double d = CentreDistance(boxes[0].det.box, boxes[1].det.box);
  std::printf("[ refine   ] matched pair 0.6 m apart -> %.4f m after refinement\n", d);
  EXPECT_LT(d, 0.6);
  EXPECT_LT(d, 0.1) << "the anchors (weight 10) dominate the shape term";
  // Equal scores: the pair closes in on its midpoint.
  EXPECT_NEAR(0.5 * (boxes[0].det.box.x + boxes[1].det.box.x), 0.3, 1e-9);
}

TEST(RefineWithLaplacianTest, MatchedPairMovesCloserTogetherInThePipeline) {
  CdkfParams p = GraphDbscanParams();
  p.clustering = false;
  CdkfPipeline pipeline(p);
  std::vector<AgentFrame> frame(2);
  frame[0].detections = {Car(0, 0), Car(30, 10)};
  frame[1].detections = {Car(0.6, 0)};
  pipeline.Step(frame);
  const auto& m = pipeline.last_measurements();
  ASSERT_EQ(m.size(), 3u);
  const double d = CentreDistance(m[0].box, m[2].box);
  std::printf("[ refine   ] in the pipeline: pair 0.6 m -> %.4f m; unmatched box moved %.4f m\n", d,
              CentreDistance(m[1].box, frame[0].detections[1].box));
  EXPECT_LT(d, 0.6);
  // Sizes and yaw are not refined.
  EXPECT_EQ(m[0].box.l, 4.0);
  EXPECT_EQ(m[0].box.yaw, 0.0);
}

// ---------------------------------------------------------------------------------------------
// CdkfPipeline with every stage off equals aggregated AB3DMOT

// A seeded 2-agent scene: moving cars, misses, noise, agent 1 slightly offset, false positives.
AgentFrames RandomScene(unsigned seed, int num_frames) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.15);
  struct Obj {
    double x, z, vx, vz, yaw, l, w;
  };
  std::vector<Obj> objs;
  for (int i = 0; i < 7; ++i) {
    objs.push_back({-40 + 80 * uni(rng), -30 + 60 * uni(rng), -1.5 + 3 * uni(rng),
                    -0.3 + 0.6 * uni(rng), -kPi + 2 * kPi * uni(rng), 3.8 + uni(rng),
                    1.7 + 0.4 * uni(rng)});
  }
  AgentFrames per_agent(2, std::vector<std::vector<Detection>>(num_frames));
  for (int f = 0; f < num_frames; ++f) {
    for (int a = 0; a < 2; ++a) {
      auto& dets = per_agent[a][f];
      const double offset = a == 1 ? 0.3 : 0.0;
      for (const Obj& o : objs) {
        if (uni(rng) < 0.2) continue;  // missed
        Detection d;
        d.box = Box3D{o.x + o.vx * f + offset + noise(rng),
                      -1.0 + 0.05 * noise(rng),
                      o.z + o.vz * f + noise(rng),
                      o.l,
                      o.w,
                      1.5,
                      o.yaw + 0.05 * noise(rng)};
        d.score = 0.3 + 0.65 * uni(rng);
        dets.push_back(d);
      }
      const int false_positives = static_cast<int>(3 * uni(rng));
      for (int k = 0; k < false_positives; ++k) {
        Detection d;
        d.box = Box3D{-60 + 120 * uni(rng),     -1.0, -40 + 80 * uni(rng), 4.0, 1.8, 1.5,
                      -kPi + 2 * kPi * uni(rng)};
        d.score = 0.1 + 0.4 * uni(rng);
        dets.push_back(d);
      }
      std::shuffle(dets.begin(), dets.end(), rng);
    }
  }
  return per_agent;
}

TEST(CdkfPipelineTest, EveryStageOffEqualsAggregatedAb3dmot) {
  CdkfParams p;
  p.graph_fusion = false;
  p.clustering = false;
  p.tracker = Ab3dmotPreset();
  for (unsigned seed : {1u, 2u, 3u}) {
    const AgentFrames scene = RandomScene(seed, 50);
    int id_pipeline = 7, id_baseline = 7;
    const auto got = TrackSequence(p, scene, &id_pipeline);
    const auto want = TrackAggregated(p.tracker, scene, &id_baseline);
    ASSERT_EQ(got.size(), want.size());
    size_t lines = 0;
    for (size_t f = 0; f < got.size(); ++f) {
      ASSERT_EQ(Ids(got[f]), Ids(want[f])) << "seed " << seed << " frame " << f;
      for (size_t i = 0; i < got[f].size(); ++i) {
        EXPECT_EQ(got[f][i].box, want[f][i].box) << "seed " << seed << " frame " << f;
        EXPECT_EQ(got[f][i].info.box, want[f][i].info.box);
        EXPECT_EQ(got[f][i].info.score, want[f][i].info.score);
      }
      lines += got[f].size();
    }
    EXPECT_EQ(id_pipeline, id_baseline);
    EXPECT_GT(lines, 100u) << "the scene produces tracks";
    EXPECT_GT(id_pipeline - 7, 7) << "duplicates and false positives start tracks";
  }
}

// ---------------------------------------------------------------------------------------------
// Occlusion gap

// One car at 1 m/frame along x, detected in frames 0-9, missed in 10-11, detected from 12 on.
std::vector<std::vector<TrackOutput>> TrackWithGap(int max_age) {
  Ab3dmotParams p = Ab3dmotPreset();
  p.affinity = Affinity::kCiou3d;
  p.giou_threshold = -0.2;
  p.max_age = max_age;
  Ab3dmotTracker trk(p);
  std::vector<std::vector<TrackOutput>> out;
  for (int f = 0; f < 25; ++f) {
    std::vector<Detection> dets;
    if (f < 10 || f >= 12) dets.push_back(Car(5.0 + 1.0 * f, 3.0));
    out.push_back(trk.Step(dets));
  }
  return out;
}

TEST(CdkfTrackerGapTest, GapShorterThanMaxAgeKeepsTheId) {
  const auto out = TrackWithGap(3);
  for (int f = 0; f < 25; ++f) EXPECT_EQ(Ids(out[f]), std::vector<int>{1}) << "frame " << f;
  EXPECT_EQ(DistinctIds(out), std::set<int>{1});
  EXPECT_NEAR(out[24][0].box.x, 29.0, 0.05);
}

TEST(CdkfTrackerGapTest, GapReachingMaxAgeStartsANewTrack) {
  const auto out = TrackWithGap(2);
  EXPECT_EQ(Ids(out[9]), std::vector<int>{1});
  EXPECT_EQ(Ids(out[10]), std::vector<int>{1}) << "coasting one frame";
  EXPECT_TRUE(out[11].empty()) << "deleted after max_age frames without update";
  EXPECT_TRUE(out[12].empty()) << "the new track needs min_hits";
  EXPECT_TRUE(out[13].empty());
  for (int f = 14; f < 25; ++f) EXPECT_EQ(Ids(out[f]), std::vector<int>{2}) << "frame " << f;
  EXPECT_EQ(DistinctIds(out), (std::set<int>{1, 2}));
}

// ---------------------------------------------------------------------------------------------
// Wavelet refinement

Ab3dmotParams WaveletTracker(bool enabled, bool detrend, int window, double alpha) {
  Ab3dmotParams p = Ab3dmotPreset();
  p.wavelet.enabled = enabled;
  p.wavelet.detrend = detrend;
  p.wavelet.window = window;
  p.wavelet.levels = 3;
  p.wavelet.alpha = alpha;
  return p;
}

// Output x of a noiseless car at x = f (1 m/frame) per frame (NaN when not output).
std::vector<double> NoiselessOutputX(const Ab3dmotParams& p, int frames) {
  Ab3dmotTracker trk(p);
  std::vector<double> xs;
  for (int f = 0; f < frames; ++f) {
    const auto out = trk.Step({Car(1.0 * f, 5.0)});
    xs.push_back(out.size() == 1 ? out[0].box.x : std::nan(""));
  }
  return xs;
}

TEST(CdkfWaveletTest, DetrendedRefinementFollowsAConstantVelocityCar) {
  for (const auto& [window, alpha] : {std::pair{16, 1.0}, std::pair{8, 0.25}}) {
    const auto xs = NoiselessOutputX(WaveletTracker(true, true, window, alpha), 60);
    double worst = 0;
    for (int f = 25; f < 60; ++f) {
      ASSERT_FALSE(std::isnan(xs[f])) << "frame " << f;
      worst = std::max(worst, std::abs(xs[f] - f));
      EXPECT_NEAR(xs[f], f, 0.05) << "window " << window << " frame " << f;
    }
    std::printf("[ wavelet  ] detrend, window %d alpha %.2f: max |x - det| = %.2e m\n", window,
                alpha, worst);
  }
}

TEST(CdkfWaveletTest, WithoutDetrendTheRefinementLagsBehind) {
  // Documents why detrend exists: Haar shrinkage of a ramp's raw samples zeroes its (equal)
  // detail coefficients and returns block means, a lag of several frames times the velocity.
  const auto xs = NoiselessOutputX(WaveletTracker(true, false, 16, 1.0), 60);
  double least = 1e9;
  for (int f = 25; f < 60; ++f) {
    least = std::min(least, f - xs[f]);
    EXPECT_GT(f - xs[f], 1.0) << "frame " << f;
  }
  std::printf("[ wavelet  ] no detrend, window 16 alpha 1: lag >= %.3f m\n", least);
}

TEST(CdkfWaveletTest, DetrendedRefinementIsNotWorseOnANoisyCar) {
  // A car at 1 m/frame with N(0, 0.2^2) noise on x and z; RMS of the output position against
  // the truth, pooled over seeds and frames 10..199, with the cdkf preset's wavelet (window 8,
  // alpha 0.25) and without wavelet.
  auto rms = [](const Ab3dmotParams& p) {
    double sum = 0;
    int n = 0;
    for (unsigned seed = 1; seed <= 5; ++seed) {
      std::mt19937 rng(seed);
      std::normal_distribution<double> noise(0.0, 0.2);
      Ab3dmotTracker trk(p);
      for (int f = 0; f < 200; ++f) {
        const double x = 10.0 + 1.0 * f, z = 5.0;
        const auto out = trk.Step({Car(x + noise(rng), z + noise(rng))});
        if (f < 10) continue;
        EXPECT_EQ(out.size(), 1u) << "seed " << seed << " frame " << f;
        for (const auto& t : out) {
          sum += (t.box.x - x) * (t.box.x - x) + (t.box.z - z) * (t.box.z - z);
          ++n;
        }
      }
    }
    return std::sqrt(sum / n);
  };
  const double plain = rms(WaveletTracker(false, true, 8, 0.25));
  const double wavelet = rms(WaveletTracker(true, true, 8, 0.25));
  const double ratio = wavelet / plain;
  std::printf(
      "[ wavelet  ] noisy car: RMS without %.4f m, with wavelet+detrend %.4f m, "
      "ratio %.4f\n",
      plain, wavelet, ratio);
  EXPECT_LE(ratio, 1.1);
}

// ---------------------------------------------------------------------------------------------
// Deduplication end to end

AgentFrames DuplicatedScene() {
  // Two agents report the same 5 cars (agent 1 0.3 m off along x, same scores) for 20 frames.
  AgentFrames per_agent(2, std::vector<std::vector<Detection>>(20));
  for (int f = 0; f < 20; ++f)
    for (int a = 0; a < 2; ++a)
      for (int c = 0; c < 5; ++c)
        per_agent[a][f].push_back(Car(10.0 * c + 0.5 * f + (a == 1 ? 0.3 : 0.0), 8.0, 0.0, 0.8));
  return per_agent;
}

TEST(CdkfPipelineTest, ClusteringRemovesDuplicatesOfSeveralAgents) {
  const AgentFrames scene = DuplicatedScene();
  int id = 1;
  const auto cdkf = TrackSequence(GraphDbscanParams(), scene, &id);
  CdkfParams dbscan_only = GraphDbscanParams();
  dbscan_only.graph_fusion = false;
  int id2 = 1;
  const auto dbscan = TrackSequence(dbscan_only, scene, &id2);
  int id3 = 1;
  const auto aggregated = TrackAggregated(Ab3dmotPreset(), scene, &id3);
  const size_t n_cdkf = DistinctIds(cdkf).size();
  const size_t n_dbscan = DistinctIds(dbscan).size();
  const size_t n_aggregated = DistinctIds(aggregated).size();
  std::printf(
      "[ dedup    ] distinct track ids: graph+dbscan %zu, dbscan %zu, aggregated "
      "AB3DMOT %zu\n",
      n_cdkf, n_dbscan, n_aggregated);
  EXPECT_EQ(n_cdkf, 5u);
  EXPECT_EQ(n_dbscan, 5u);
  EXPECT_GE(n_aggregated, 9u);
  EXPECT_LE(n_aggregated, 10u);
  for (size_t f = 0; f < cdkf.size(); ++f) EXPECT_EQ(cdkf[f].size(), 5u) << "frame " << f;
  // The representatives' scores are boosted: 1 - 0.2^2.
  EXPECT_NEAR(cdkf.back()[0].info.score, 0.96, 1e-12);
}

// Cars and pedestrians in the same place, seen by two agents: each class is tracked as if it
// were alone in the scene (the same boxes, frame by frame, as TrackSequence of that class's
// detections only, a pedestrian class that appears only at frame 6 included), ids are unique
// across classes, and no track ever changes class.
TEST(PerClassPipelineTest, EachClassIsTrackedAsIfAloneWithIdsUniqueAcrossClasses) {
  constexpr int kFrames = 30;
  auto scene_of = [&](bool cars, bool pedestrians) {
    AgentFrames scene(2, std::vector<std::vector<Detection>>(kFrames));
    for (int f = 0; f < kFrames; ++f) {
      for (int a = 0; a < 2; ++a) {
        for (int k = 0; k < 3; ++k) {
          const double x = 5.0 * k + 0.4 * f + 0.05 * a, z = 2.0 * k - 0.1 * f;
          if (cars) scene[a][f].push_back(Car(x, z, 0.1 * k, 0.9 - 0.1 * k));
          if (pedestrians && f >= 6 && (f + k) % 7 != 0) {  // a missed detection now and then
            Detection p = Car(x + 0.3, z - 0.2, 0.0, 0.7);
            p.type = 1;  // Pedestrian, overlapping the car
            p.box.l = 0.8;
            p.box.w = 0.6;
            p.box.h = 1.7;
            scene[a][f].push_back(p);
          }
        }
      }
    }
    return scene;
  };
  const CdkfParams params = GraphDbscanParams();
  int next = 1;
  const auto both = TrackSequence(params, scene_of(true, true), &next);
  int next_car = 1, next_ped = 1;
  const auto cars = TrackSequence(params, scene_of(true, false), &next_car);
  const auto peds = TrackSequence(params, scene_of(false, true), &next_ped);
  EXPECT_EQ(next - 1, (next_car - 1) + (next_ped - 1)) << "one counter, every id used once";
  std::map<int, int> class_of;        // id -> type
  std::map<int, int> car_id, ped_id;  // merged id -> the id of the class alone
  ASSERT_EQ(both.size(), static_cast<size_t>(kFrames));
  for (int f = 0; f < kFrames; ++f) {
    std::vector<TrackOutput> got_cars, got_peds;
    for (const TrackOutput& t : both[f]) {
      auto [it, fresh] = class_of.emplace(t.id, t.info.type);
      EXPECT_EQ(it->second, t.info.type) << "track " << t.id << " changed class at frame " << f;
      (t.info.type == 1 ? got_peds : got_cars).push_back(t);
    }
    // Classes in ascending id order: pedestrians (1) before cars (2).
    if (!got_peds.empty() && !got_cars.empty()) {
      EXPECT_EQ(both[f].front().info.type, 1) << "frame " << f;
    }
    for (const auto& [got, alone, ids] :
         {std::tuple{&got_cars, &cars[f], &car_id}, std::tuple{&got_peds, &peds[f], &ped_id}}) {
      ASSERT_EQ(got->size(), alone->size()) << "frame " << f;
      for (size_t i = 0; i < got->size(); ++i) {
        EXPECT_EQ((*got)[i].box, (*alone)[i].box) << "frame " << f << " track " << i;
        auto [it, fresh] = ids->emplace((*got)[i].id, (*alone)[i].id);
        EXPECT_EQ(it->second, (*alone)[i].id) << "the id maps one to one, frame " << f;
      }
    }
  }
  EXPECT_GT(car_id.size(), 0u);
  EXPECT_GT(ped_id.size(), 0u);
  for (int f = 0; f < 6; ++f) {
    for (const TrackOutput& t : both[f]) EXPECT_EQ(t.info.type, 2) << "no pedestrian before 6";
  }
}

}  // namespace
}  // namespace cdkf::tracker
