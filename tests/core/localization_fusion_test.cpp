// The localization-aware fusion of CdkfPipeline (error-model sigmas, inverse-variance and
// best-localized anchors, the consistency gate, representative rules, the score of a cluster),
// the paper's rules on a hand-checked frame, and the track-level cascade (StepSequential).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "cdkf/tracker/ab3dmot.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::tracker {
namespace {

// A car whose centre error the model puts at `sigma` [m] on each axis.
Detection Car(double x, double z, double score, double sigma) {
  Detection d;
  d.box = Box3D{x, -1.0, z, 4.0, 2.0, 1.5, 0.0};
  d.score = score;
  d.sigma = ErrorSigma::Constant(0.05);
  d.sigma.head<3>().setConstant(sigma);
  return d;
}

FrameBox At(const Detection& det, int agent, int index) { return FrameBox{det, agent, index}; }

// A model where the ego's boxes have sigma 0.1 m and the cooperative agents' 0.5 m (all
// components alike, independent of range and score).
std::shared_ptr<const DetectionErrorModel> TwoLevelModel() {
  auto m = std::make_shared<DetectionErrorModel>();
  for (int k = 0; k < kErrorDim; ++k) {
    m->ego.line[k] = {std::log(0.1), 0, 0};
    m->cooperative.line[k] = {std::log(0.5), 0, 0};
  }
  return m;
}

// The paper's stages with Laplacian parameters that leave unanchored boxes alone.
CdkfParams Params() {
  CdkfParams p;
  p.graph_fusion = true;
  p.cross_agent_ciou_threshold = 0.0;
  p.laplacian.edge_scale = 1.0;
  p.laplacian.anchor_weight = 10.0;
  p.laplacian.regularization = 1.0;
  p.clustering = true;
  p.dbscan_eps = 1.0;
  p.tracker = Ab3dmotPreset();
  p.tracker.affinity = Affinity::kCiou3d;
  return p;
}

TEST(AssignErrorsTest, RangeIsFromTheDetectingAgentsSensor) {
  auto model = std::make_shared<DetectionErrorModel>();
  model->ego.line[kErrX] = {std::log(0.1), 0.02, 0};
  model->cooperative.line[kErrX] = {std::log(0.3), 0.02, 0};
  std::vector<AgentFrame> frame(2);
  frame[0].detections = {Car(30, 0, 0.8, 0)};
  frame[1].detections = {Car(10, 0, 0.8, 0)};  // 10 m ahead of agent 1, which sits 20 m ahead
  frame[1].ego_T_agent = PlanarTransform{20, 0, 0};
  std::vector<FrameBox> boxes = ProjectToEgo(frame);
  AssignErrors(*model, frame, &boxes);
  ASSERT_EQ(boxes.size(), 2u);
  EXPECT_DOUBLE_EQ(boxes[1].det.box.x, 30.0);  // both at 30 m from the ego
  EXPECT_NEAR(boxes[0].det.sigma[kErrX], 0.1 * std::exp(0.02 * 30), 1e-12);
  EXPECT_NEAR(boxes[1].det.sigma[kErrX], 0.3 * std::exp(0.02 * 10), 1e-12);
}

TEST(LocalizationFusionTest, InverseVarianceAnchorsPullTheNoisyBoxToThePreciseOne) {
  // A precise ego box (sigma 0.1) and a noisy, more confident agent-1 box (sigma 0.5) 1 m apart.
  std::vector<FrameBox> boxes = {At(Car(20.0, 0.0, 0.6, 0.1), 0, 0),
                                 At(Car(21.0, 0.0, 0.9, 0.5), 1, 0)};
  const auto groups = MatchAcrossAgents(boxes, 0.0);
  ASSERT_EQ(groups.size(), 1u);
  std::vector<FrameBox> by_score = boxes, by_variance = boxes;
  RefineWithLaplacian(groups, Params().laplacian, &by_score, AnchorWeighting::kScore);
  RefineWithLaplacian(groups, Params().laplacian, &by_variance, AnchorWeighting::kInverseVariance);
  // Weights 1/0.01 and 1/0.25: the fused centre lies 1/26 of the way, 0.038 m, from the ego box;
  // the scores would put it 0.6 m from it.
  const double fused = 20.0 + 1.0 * (1 / 0.25) / (1 / 0.01 + 1 / 0.25);
  for (const FrameBox& b : by_variance) EXPECT_NEAR(b.det.box.x, fused, 0.02) << b.agent;
  for (const FrameBox& b : by_score) EXPECT_NEAR(b.det.box.x, 20.0 + 0.9 / 1.5, 0.02) << b.agent;
  std::vector<FrameBox> by_best = boxes;
  RefineWithLaplacian(groups, Params().laplacian, &by_best, AnchorWeighting::kBestLocalized);
  for (const FrameBox& b : by_best) EXPECT_NEAR(b.det.box.x, 20.0, 0.02) << b.agent;
}

TEST(LocalizationFusionTest, RepresentativeRulesAndTheDecoupledScore) {
  const std::vector<FrameBox> boxes = {At(Car(20.0, 0.0, 0.6, 0.1), 0, 0),
                                       At(Car(20.4, 0.0, 0.9, 0.5), 1, 0)};
  CdkfParams p = Params();
  // The paper: the most confident box, boosted.
  std::vector<Detection> r = SelectRepresentatives(boxes, p);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_DOUBLE_EQ(r[0].box.x, 20.4);
  EXPECT_DOUBLE_EQ(r[0].score, 1 - 0.1 * 0.1);
  // Best localized: the ego's box, with the cluster's (boosted) highest score all the same.
  p.representative = RepresentativeRule::kBestLocalized;
  r = SelectRepresentatives(boxes, p);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_DOUBLE_EQ(r[0].box.x, 20.0);
  EXPECT_DOUBLE_EQ(r[0].score, 1 - 0.1 * 0.1);
  EXPECT_DOUBLE_EQ(r[0].sigma[kErrX], 0.1);
  // Fused: the inverse-variance mean of the centres, with the fused (smaller) sigma.
  p.representative = RepresentativeRule::kFused;
  r = SelectRepresentatives(boxes, p);
  ASSERT_EQ(r.size(), 1u);
  const double w0 = 1 / 0.01, w1 = 1 / 0.25;
  EXPECT_NEAR(r[0].box.x, (w0 * 20.0 + w1 * 20.4) / (w0 + w1), 1e-12);
  EXPECT_NEAR(r[0].sigma[kErrX], std::sqrt(1 / (w0 + w1)), 1e-12);
  EXPECT_LT(r[0].sigma[kErrX], 0.1);
}

TEST(LocalizationFusionTest, ADisagreeingPairStaysTwoBoxes) {
  // Two cars 0.9 m apart whose boxes overlap (CIoU > 0) and fall in one DBSCAN cluster, each seen
  // precisely by one agent: 0.9 m is 6.4 of the pair's combined sigmas (sqrt(0.1^2 + 0.1^2)).
  Detection a = Car(20.0, 0.0, 0.8, 0.1), b = Car(20.9, 0.0, 0.7, 0.1);
  const std::vector<FrameBox> boxes = {At(a, 0, 0), At(b, 1, 0)};
  EXPECT_NEAR(CentreMahalanobis2(a, b), 0.81 / 0.02, 1e-9);
  CdkfParams p = Params();
  p.representative = RepresentativeRule::kBestLocalized;
  // Without the gate they are one object.
  EXPECT_EQ(MatchAcrossAgents(boxes, 0.0).size(), 1u);
  EXPECT_EQ(SelectRepresentatives(boxes, p).size(), 1u);
  // With a gate of 11.34 (chi-square, 3 dof, 99 %) they are two; the less precise one (ties: the
  // later) is disputed and its score scaled.
  p.consistency_gate = 11.34;
  p.disputed_score_factor = 0.5;
  EXPECT_EQ(MatchAcrossAgents(boxes, 0.0, false, p.consistency_gate).size(), 2u);
  const std::vector<Detection> r = SelectRepresentatives(boxes, p);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_DOUBLE_EQ(r[0].box.x, 20.0);
  EXPECT_DOUBLE_EQ(r[0].score, 0.8);  // a group of one: no boost
  EXPECT_DOUBLE_EQ(r[1].box.x, 20.9);
  EXPECT_DOUBLE_EQ(r[1].score, 0.7 * 0.5);
  // A noisy pair the same distance apart agrees (0.81 / 0.5 < 11.34) and stays one box.
  const std::vector<FrameBox> noisy = {At(Car(20.0, 0.0, 0.8, 0.5), 0, 0),
                                       At(Car(20.9, 0.0, 0.7, 0.5), 1, 0)};
  EXPECT_EQ(SelectRepresentatives(noisy, p).size(), 1u);
}

TEST(LocalizationFusionTest, ThePipelineKeepsThePreciseBoxOfAPair) {
  CdkfParams p = Params();
  p.error_model = TwoLevelModel();
  p.anchor_weighting = AnchorWeighting::kBestLocalized;
  p.representative = RepresentativeRule::kBestLocalized;
  p.tracker.min_hits = 1;
  CdkfPipeline pipeline(p);
  std::vector<AgentFrame> frame(2);
  frame[0].detections = {Car(20.0, 3.0, 0.5, 0)};
  frame[1].detections = {Car(20.6, 3.2, 0.9, 0)};
  pipeline.Step(frame);
  const std::vector<Detection>& m = pipeline.last_measurements();
  ASSERT_EQ(m.size(), 1u);
  // The anchored ego box keeps its place but for the 1 m-scale Laplacian's pull of its partner.
  EXPECT_NEAR(m[0].box.x, 20.0, 0.01);
  EXPECT_NEAR(m[0].box.z, 3.0, 0.01);
  EXPECT_NEAR(m[0].sigma[kErrX], 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(m[0].score, 1 - 0.1 * 0.1);
}

// The paper's rules on a hand-checked frame: ego boxes A (10, 0) score 0.6 and C (30, 5) score
// 0.5; agent 1's boxes B (10.5, 0) score 0.9 (the same car as A) and D (50, -5) score 0.4.
TEST(PaperRulesTest, AHandCheckedFrameStepByStep) {
  std::vector<AgentFrame> frame(2);
  frame[0].detections = {Car(10.0, 0.0, 0.6, 0), Car(30.0, 5.0, 0.5, 0)};
  frame[1].detections = {Car(10.5, 0.0, 0.9, 0), Car(50.0, -5.0, 0.4, 0)};
  std::vector<FrameBox> boxes = ProjectToEgo(frame);
  // 1. Cross-agent CIoU + Hungarian: A-B match (they overlap), C and D stay alone.
  const auto groups = MatchAcrossAgents(boxes, 0.0);
  ASSERT_EQ(groups.size(), 3u);
  EXPECT_EQ(groups[0], (std::vector<int>{0, 2}));
  EXPECT_EQ(groups[1], (std::vector<int>{1}));
  EXPECT_EQ(groups[2], (std::vector<int>{3}));
  // 2. Anchors at the confidence-weighted mean (0.6 * 10 + 0.9 * 10.5) / 1.5 = 10.3; with anchor
  // weight 10 against the data row of weight 1 both boxes land within 1 % of 0.3 m of it.
  CdkfParams p = Params();
  p.laplacian.edge_scale = 10.0;
  RefineWithLaplacian(groups, p.laplacian, &boxes);
  EXPECT_NEAR(boxes[0].det.box.x, 10.3, 0.02);
  EXPECT_NEAR(boxes[2].det.box.x, 10.3, 0.02);
  // 3. DBSCAN (eps 1 m) puts A and B in one cluster; the most confident box (B) is kept with the
  // score 1 - (1 - 0.9)^2 = 0.99; C and D are clusters of one and keep theirs.
  const std::vector<Detection> r = SelectRepresentatives(boxes, p);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_DOUBLE_EQ(r[0].score, 0.99);
  EXPECT_DOUBLE_EQ(r[0].box.l, 4.0);
  EXPECT_NEAR(r[0].box.x, 10.3, 0.02);
  EXPECT_DOUBLE_EQ(r[1].score, 0.5);
  EXPECT_DOUBLE_EQ(r[2].score, 0.4);
}

// ---------------------------------------------------------------------------------------------
// The cascade: sequential per-agent updates.

TEST(StepSequentialTest, AgentsUpdateOneTrackInTurnWithOneHitAFrame) {
  Ab3dmotParams p = Ab3dmotPreset();
  p.affinity = Affinity::kCiou3d;
  p.min_hits = 2;
  p.per_detection_noise = true;
  Ab3dmotTracker trk(p);
  // Frame 1: the ego sees the car; agent 1 sees it too, and matches the track the ego's box just
  // started instead of starting a second one.
  auto out = trk.StepSequential({{Car(10.0, 0.0, 0.8, 0.1)}, {Car(10.4, 0.0, 0.8, 0.5)}});
  EXPECT_EQ(trk.num_tracks(), 1);
  ASSERT_EQ(out.size(), 1u);  // the first frames are output regardless of hits
  // The new track (P0 = 10) takes most of agent 1's measurement; a noisier one moves it less.
  EXPECT_GT(out[0].box.x, 10.0);
  EXPECT_LT(out[0].box.x, 10.4);
  Ab3dmotTracker noisier(p);
  const auto far = noisier.StepSequential({{Car(10.0, 0.0, 0.8, 0.1)}, {Car(10.4, 0.0, 0.8, 3.0)}});
  ASSERT_EQ(far.size(), 1u);
  EXPECT_LT(far[0].box.x, out[0].box.x);
  // Frame 5: a second car seen by agent 1 alone starts a track of its own.
  for (int f = 2; f <= 4; ++f) trk.StepSequential({{Car(10.0, 0.0, 0.8, 0.1)}, {}});
  trk.StepSequential({{Car(10.0, 0.0, 0.8, 0.1)}, {Car(40.0, 8.0, 0.6, 0.5)}});
  EXPECT_EQ(trk.num_tracks(), 2);
}

TEST(StepSequentialTest, ATrackUpdatedByTwoAgentsCountsOneHit) {
  Ab3dmotParams p = Ab3dmotPreset();
  p.min_hits = 2;
  p.max_age = 5;
  Ab3dmotTracker trk(p);
  // Frame 1: born from the ego's box, updated by agent 1's: one hit (two if each update counted).
  trk.StepSequential({{Car(10.0, 0.0, 0.8, 0)}, {Car(10.2, 0.0, 0.8, 0)}});
  for (int f = 2; f <= 3; ++f) trk.StepSequential({{}, {}});
  // Frame 4 (past the first min_hits frames): one hit < min_hits 2, so the coasting track is not
  // output.
  EXPECT_EQ(trk.num_tracks(), 1);
  EXPECT_TRUE(trk.StepSequential({{}, {}}).empty());
}

TEST(StepSequentialTest, OneAgentEqualsStep) {
  Ab3dmotParams p = Ab3dmotPreset();
  Ab3dmotTracker a(p), b(p);
  for (int f = 0; f < 10; ++f) {
    const std::vector<Detection> dets = {Car(10.0 + f, 0.0, 0.8, 0), Car(30.0 - f, 5.0, 0.7, 0)};
    const auto x = a.Step(dets);
    const auto y = b.StepSequential({dets});
    ASSERT_EQ(x.size(), y.size());
    for (size_t i = 0; i < x.size(); ++i) {
      EXPECT_EQ(x[i].id, y[i].id);
      EXPECT_EQ(x[i].box, y[i].box);
    }
  }
}

TEST(KalmanUpdateBoxTest, DiagonalNoiseOfEqualEntriesIsTheScalarFormBitForBit) {
  KalmanState x0;
  x0 << 1, 2, 3, 0.4, 4, 2, 1.5, 0.1, 0, 0.2;
  KalmanCovariance p0 = KalmanCovariance::Identity() * 10;
  p0(0, 7) = p0(7, 0) = 2.5;
  KalmanMeasurement z;
  z << 1.3, 2.1, 2.8, 0.5, 4.2, 1.9, 1.6;
  KalmanState xs = x0, xd = x0;
  KalmanCovariance ps = p0, pd = p0;
  KalmanUpdateBox(z, 0.7, &xs, &ps);
  KalmanUpdateBox(z, KalmanMeasurement::Constant(0.7), &xd, &pd);
  EXPECT_EQ(xs, xd);
  EXPECT_EQ(ps, pd);
  // A noisier x measurement moves x less.
  KalmanMeasurement r = KalmanMeasurement::Constant(0.7);
  r[0] = 7.0;
  KalmanState xn = x0;
  KalmanCovariance pn = p0;
  KalmanUpdateBox(z, r, &xn, &pn);
  EXPECT_LT(std::abs(xn[0] - x0[0]), std::abs(xs[0] - x0[0]));
  EXPECT_GT(pn(0, 0), ps(0, 0));
}

}  // namespace
}  // namespace cdkf::tracker
