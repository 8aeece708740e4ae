// The learned filter's recursion (Eqs. 1-3) on hand-set weights, and the tracker using it.
#include "cdkf/filter/learned_kf.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::filter {
namespace {

State Car(double x, double yaw = 0.1) {
  State s;
  s << x, -1.0, 2.0, yaw, 4.5, 1.9, 1.6;
  return s;
}

TEST(LearnedKfTest, ZeroNetworkPredictsNoMotionAndAveragesWithHalfGain) {
  const LearnedKfWeights w = LearnedKfWeights::Zero();  // residual 0, gain sigmoid(0) = 0.5
  LearnedTrackState t = LearnedTrackState::Start(Car(0));
  std::vector<LearnedTrackState*> ts = {&t};
  std::vector<State> priors;
  PredictBatch(w, ts, &priors);
  EXPECT_EQ(priors[0], Car(0));  // Eq. (2) with dx = 0
  const State z = Car(1.0);
  UpdateBatch(w, ts, {&z});
  EXPECT_NEAR(t.posterior()[kX], 0.5, 1e-12);  // Eq. (3) with G = 0.5 I
  EXPECT_EQ(t.updates, 2);
}

TEST(LearnedKfTest, ANoiseAwareGainTrustsAPreciseMeasurementMore) {
  // A gain whose x logit falls with log(sigma_x / scale_x) through one GRU candidate unit:
  // n = tanh(log sigma_x), h = n / 2 (update gate sigmoid(0)), logit = -2 h / tanh(1); about 0.82
  // for sigma 0.1 m and 0.26 for 3 m.
  LearnedKfWeights w = LearnedKfWeights::Zero(/*noise_input=*/true);
  ASSERT_TRUE(w.ShapesValid());
  ASSERT_TRUE(w.NoiseInput());
  EXPECT_FALSE(LearnedKfWeights::Zero().NoiseInput());
  // The GRU's update gate z = sigmoid(0) = 0.5 and candidate n = tanh(w_ih x) in hidden unit 0.
  w.w_ih(2 * kGruHidden, kGainIn + kX) = 1.0f;
  w.w_out(kX, 0) = -2.0f / std::tanh(1.0f);
  auto gain_for = [&](double sigma_x) {
    LearnedTrackState t = LearnedTrackState::Start(Car(0));
    std::vector<LearnedTrackState*> ts = {&t};
    std::vector<State> priors;
    PredictBatch(w, ts, &priors);
    const State z = Car(1.0);
    State sigma = State::Constant(0.1);
    sigma[kX] = sigma_x;
    const std::vector<const State*> sigmas = {&sigma};
    LearnedKfWorkspace ws;
    UpdateBatch(w, ts, {&z}, &sigmas, &ws);
    return t.posterior()[kX];  // = gain * innovation of 1
  };
  const double precise = gain_for(0.1), noisy = gain_for(3.0);
  EXPECT_GT(precise, noisy);
  EXPECT_GT(precise, 0.5);
  EXPECT_LT(noisy, 0.5);
  EXPECT_EQ(NoiseFeatures(State::Constant(0.1))[kX],
            static_cast<float>(std::log(0.1 / kFeatureScale[kX])));
}

TEST(LearnedKfTest, MissedFrameKeepsThePriorAndShrinksBeta) {
  LearnedKfWeights w = LearnedKfWeights::Zero();
  w.b3(kX) = 1.0f;  // residual of +1 (times the x feature scale) per frame
  LearnedTrackState t = LearnedTrackState::Start(Car(0));
  std::vector<LearnedTrackState*> ts = {&t};
  std::vector<State> priors;
  for (int k = 1; k <= 3; ++k) {  // ramp beta up to 1
    PredictBatch(w, ts, &priors);
    const State z = priors[0];
    UpdateBatch(w, ts, {&z});
  }
  EXPECT_DOUBLE_EQ(t.beta, 1.0);
  PredictBatch(w, ts, &priors);
  const State prior = priors[0];
  UpdateBatch(w, ts, {nullptr});
  EXPECT_EQ(t.posterior(), prior);  // no measurement: posterior = prior
  EXPECT_DOUBLE_EQ(t.beta, 0.5);
  EXPECT_EQ(t.misses, 1);
  for (int k = 0; k < 6; ++k) {
    PredictBatch(w, ts, &priors);
    UpdateBatch(w, ts, {nullptr});
  }
  EXPECT_DOUBLE_EQ(t.beta, 0.1);  // floor
}

TEST(LearnedKfTest, HeadingFlippedByPiIsCorrectedBeforeTheUpdate) {
  const LearnedKfWeights w = LearnedKfWeights::Zero();
  LearnedTrackState t = LearnedTrackState::Start(Car(0, 0.2));
  std::vector<LearnedTrackState*> ts = {&t};
  std::vector<State> priors;
  PredictBatch(w, ts, &priors);
  const State z = Car(0, 0.2 + std::numbers::pi);
  UpdateBatch(w, ts, {&z});
  EXPECT_NEAR(t.posterior()[kYaw], 0.2, 1e-9);
}

TEST(LearnedKfTest, BatchedStepEqualsOneTrackAtATime) {
  LearnedKfWeights w = LearnedKfWeights::Zero();
  for (int r = 0; r < w.w1.rows(); ++r)
    for (int c = 0; c < w.w1.cols(); ++c)
      w.w1(r, c) = 0.01f * static_cast<float>((r * 7 + c) % 13 - 6);
  w.w3.setConstant(0.05f);
  w.w_ih.setConstant(0.02f);
  w.w_out.setConstant(0.1f);
  LearnedTrackState a = LearnedTrackState::Start(Car(0)), b = LearnedTrackState::Start(Car(5));
  LearnedTrackState a1 = a, b1 = b;
  std::vector<LearnedTrackState*> both = {&a, &b}, only_a = {&a1}, only_b = {&b1};
  std::vector<State> p2, pa, pb;
  for (int k = 1; k < 6; ++k) {
    PredictBatch(w, both, &p2);
    PredictBatch(w, only_a, &pa);
    PredictBatch(w, only_b, &pb);
    EXPECT_EQ(p2[0], pa[0]);
    EXPECT_EQ(p2[1], pb[0]);
    const State za = Car(0.8 * k), zb = Car(5 - 0.5 * k);
    UpdateBatch(w, both, {&za, &zb});
    UpdateBatch(w, only_a, {&za});
    UpdateBatch(w, only_b, {&zb});
  }
  EXPECT_EQ(a.posterior(), a1.posterior());
  EXPECT_EQ(b.posterior(), b1.posterior());
}

TEST(LearnedKfTrackerTest, TrackerWithLearnedFilterFollowsACarAcrossAGap) {
  tracker::Ab3dmotParams p = tracker::Ab3dmotPreset();
  p.motion = tracker::MotionModel::kLearned;
  auto w = std::make_shared<LearnedKfWeights>(LearnedKfWeights::Zero());
  p.learned = w;
  p.max_age = 3;
  tracker::Ab3dmotTracker trk(p);
  for (int f = 0; f < 20; ++f) {
    std::vector<tracker::Detection> dets;
    if (f != 8) {  // one missed frame
      tracker::Detection d;
      d.box = Box3D{0.3 * f, -1.0, 2.0, 4.5, 1.9, 1.6, 0.0};
      d.score = 0.9;
      dets.push_back(d);
    }
    trk.Step(dets);
  }
  EXPECT_EQ(trk.next_id(), 2) << "one track throughout";
}

}  // namespace
}  // namespace cdkf::filter
