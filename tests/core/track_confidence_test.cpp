// The track confidence model (tracker/track_confidence.h): the fit recovers known weights from
// logistic data, is deterministic and refuses what it cannot fit; probabilities stay in [0, 1];
// the calibration counts by hand; the output policy rescores and drops; the tracker reports each
// track's hits, misses and age; the clustering counts the agents a measurement fused; with a
// model the pipeline's outputs are those without it, rescored and filtered.
#include "cdkf/tracker/track_confidence.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>

#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::tracker {
namespace {

// Uniform in [0, 1) from the generator's raw bits (the same on every standard library).
double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

TrackConfidenceFeatures RandomFeatures(std::mt19937_64& rng) {
  TrackConfidenceFeatures f;
  f.hits = 1 + static_cast<int>(Uniform(rng) * 40);
  f.time_since_update = static_cast<int>(Uniform(rng) * 3);
  f.age = static_cast<int>(Uniform(rng) * 60);
  f.agents = 1 + static_cast<int>(Uniform(rng) * 2);
  f.score = Uniform(rng);
  f.centre_sigma = 0.1 + 2 * Uniform(rng);
  f.range = 80 * Uniform(rng);
  return f;
}

// A model with known coefficients on the raw inputs: logit = b + c . ConfidenceInputs(f).
struct TrueModel {
  ConfidenceVec c;
  double b;
  double Logit(const TrackConfidenceFeatures& f) const { return b + c.dot(ConfidenceInputs(f)); }
};

std::vector<ConfidenceSample> Draw(const TrueModel& truth, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<ConfidenceSample> out;
  for (int i = 0; i < n; ++i) {
    ConfidenceSample s;
    s.features = RandomFeatures(rng);
    s.label = Uniform(rng) < 1 / (1 + std::exp(-truth.Logit(s.features)));
    out.push_back(s);
  }
  return out;
}

double MeanLogLikelihood(const std::vector<ConfidenceSample>& samples,
                         const std::function<double(const TrackConfidenceFeatures&)>& logit) {
  double ll = 0;
  for (const ConfidenceSample& s : samples) {
    const double z = logit(s.features);
    ll += s.label ? -std::log1p(std::exp(-z)) : -std::log1p(std::exp(z));
  }
  return ll / static_cast<double>(samples.size());
}

TEST(TrackConfidenceFit, RecoversKnownWeightsOnSyntheticLogisticData) {
  TrueModel truth;
  truth.c << 0.9, -1.2, 0.3, 0.8, 2.5, -0.6, -0.02;
  truth.b = -1.0;
  const std::vector<ConfidenceSample> samples = Draw(truth, 40000, 7);
  ConfidenceFitOptions options;
  options.l2 = 1e-9;
  Result<TrackConfidenceModel> m = FitTrackConfidence(samples, options);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_TRUE(m->Valid());
  // The standardized weight of the truth is c_k * scale_k; its standard error here is about
  // 0.02-0.04, so 0.15 is several of them.
  for (int k = 0; k < kConfidenceDim; ++k) {
    EXPECT_NEAR(m->weight[k], truth.c[k] * m->scale[k], 0.15)
        << kConfidenceInputNames[k] << " scale " << m->scale[k];
  }
  // The same logits on fresh features (bias and standardization together).
  std::mt19937_64 rng(99);
  for (int i = 0; i < 200; ++i) {
    const TrackConfidenceFeatures f = RandomFeatures(rng);
    EXPECT_NEAR(m->Logit(f), truth.Logit(f), 0.35) << "features " << i;
  }
  // Maximum likelihood: at least as likely on its own samples as the truth.
  const double fitted = MeanLogLikelihood(samples, [&](const auto& f) { return m->Logit(f); });
  const double true_ll = MeanLogLikelihood(samples, [&](const auto& f) { return truth.Logit(f); });
  EXPECT_GE(fitted, true_ll - 1e-9);
}

TEST(TrackConfidenceFit, IsDeterministic) {
  TrueModel truth;
  truth.c << 0.5, -1, 0, 0.5, 2, 0, 0;
  truth.b = 0.2;
  const std::vector<ConfidenceSample> samples = Draw(truth, 3000, 3);
  Result<TrackConfidenceModel> a = FitTrackConfidence(samples);
  Result<TrackConfidenceModel> b = FitTrackConfidence(samples);
  ASSERT_TRUE(a.ok() && b.ok());
  for (int k = 0; k < kConfidenceDim; ++k) {
    EXPECT_EQ(a->weight[k], b->weight[k]);
    EXPECT_EQ(a->mean[k], b->mean[k]);
    EXPECT_EQ(a->scale[k], b->scale[k]);
  }
  EXPECT_EQ(a->bias, b->bias);
}

TEST(TrackConfidenceFit, ThePenaltyShrinksTheWeightsAndKeepsSeparableDataFinite) {
  // Perfectly separable by the score: without a penalty the weight would grow without bound.
  std::vector<ConfidenceSample> samples;
  for (int i = 0; i < 200; ++i) {
    ConfidenceSample s;
    s.features.score = i / 200.0;
    s.label = i >= 100;
    samples.push_back(s);
  }
  ConfidenceFitOptions weak, strong;
  weak.l2 = 1e-3;
  strong.l2 = 1e-1;
  Result<TrackConfidenceModel> a = FitTrackConfidence(samples, weak);
  Result<TrackConfidenceModel> b = FitTrackConfidence(samples, strong);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  EXPECT_TRUE(a->Valid());
  EXPECT_GT(a->weight[kScore], b->weight[kScore]);
  EXPECT_GT(b->weight[kScore], 0);
  // A constant input (hits is 1 everywhere) keeps scale 1 and gets no weight.
  EXPECT_EQ(a->scale[kLogHits], 1.0);
  EXPECT_NEAR(a->weight[kLogHits], 0.0, 1e-12);
}

TEST(TrackConfidenceFit, RefusesWhatItCannotFit) {
  EXPECT_FALSE(FitTrackConfidence({}).ok());
  std::vector<ConfidenceSample> all_true(10);
  for (auto& s : all_true) s.label = true;
  Result<TrackConfidenceModel> one = FitTrackConfidence(all_true);
  ASSERT_FALSE(one.ok());
  EXPECT_NE(one.status().message().find("label true"), std::string::npos) << one.status().message();
  std::vector<ConfidenceSample> mixed(4);
  mixed[0].label = true;
  mixed[2].features.range = std::numeric_limits<double>::infinity();
  Result<TrackConfidenceModel> bad = FitTrackConfidence(mixed);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("sample 2"), std::string::npos) << bad.status().message();
  mixed[2].features.range = 0;
  ConfidenceFitOptions zero;
  zero.l2 = 0;
  EXPECT_FALSE(FitTrackConfidence(mixed, zero).ok());
}

TEST(TrackConfidenceModel, ProbabilitiesStayInTheUnitInterval) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 2000; ++i) {
    TrackConfidenceModel m;
    for (int k = 0; k < kConfidenceDim; ++k) {
      m.mean[k] = 100 * (Uniform(rng) - 0.5);
      m.scale[k] = 1e-3 + Uniform(rng);
      m.weight[k] = 1e3 * (Uniform(rng) - 0.5);
    }
    m.bias = 1e3 * (Uniform(rng) - 0.5);
    const TrackConfidenceFeatures f = RandomFeatures(rng);
    const double p = m.Probability(f);
    ASSERT_GE(p, 0.0) << "model " << i;
    ASSERT_LE(p, 1.0) << "model " << i;
  }
  TrackConfidenceModel m;
  m.weight[kRange] = 1;
  TrackConfidenceFeatures nan;
  nan.range = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(m.Probability(nan), 0.0);
  TrackConfidenceFeatures zero;
  EXPECT_DOUBLE_EQ(m.Probability(zero), 0.5);  // logit 0
}

TEST(TrackConfidenceCalibration, CountsByHand) {
  // Logit = 2 score with the score in {0, ln 3 / 2}: probabilities 0.5 and 0.75; one sample at
  // p = 0.5 (bin 5, false) and two at p = 0.75 (bin 7, one true).
  TrackConfidenceModel m;
  m.weight[kScore] = 2;
  std::vector<ConfidenceSample> s(3);
  s[0].features.score = 0;
  s[1].features.score = std::log(3.0) / 2;
  s[1].label = true;
  s[2].features.score = std::log(3.0) / 2;
  const ConfidenceCalibration c = CalibrateTrackConfidence(m, s, 0.5);
  EXPECT_EQ(c.samples, 3);
  EXPECT_EQ(c.bins[5].count, 1);
  EXPECT_DOUBLE_EQ(c.bins[5].observed_rate, 0.0);
  EXPECT_EQ(c.bins[7].count, 2);
  EXPECT_NEAR(c.bins[7].mean_predicted, 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(c.bins[7].observed_rate, 0.5);
  EXPECT_NEAR(c.brier, (0.25 + 0.0625 + 0.5625) / 3, 1e-12);
  EXPECT_NEAR(c.log_loss, -(std::log(0.5) + std::log(0.75) + std::log(0.25)) / 3, 1e-12);
  EXPECT_NEAR(c.brier_constant, 0.25, 1e-12);
  EXPECT_NEAR(c.log_loss_constant, std::log(2.0), 1e-12);
}

// Pooling the calibrations of parts is calibrating all their samples at once (one model here).
TEST(TrackConfidenceCalibration, PooledPartsAreTheWholeSamples) {
  TrackConfidenceModel model;
  model.weight[kLogHits] = 1;
  model.bias = -1.5;
  std::vector<ConfidenceSample> all, a, b;
  for (int i = 0; i < 40; ++i) {
    ConfidenceSample s;
    s.features.hits = i % 11;
    s.label = (i * 7) % 3 == 0;
    all.push_back(s);
    (i < 15 ? a : b).push_back(s);
  }
  const ConfidenceCalibration whole = CalibrateTrackConfidence(model, all, 0.4);
  const ConfidenceCalibration pooled = PoolCalibrations(
      {CalibrateTrackConfidence(model, a, 0.4), CalibrateTrackConfidence(model, b, 0.4)});
  EXPECT_EQ(pooled.samples, whole.samples);
  EXPECT_NEAR(pooled.base_rate, 0.4, 1e-12);
  EXPECT_NEAR(pooled.log_loss, whole.log_loss, 1e-12);
  EXPECT_NEAR(pooled.brier, whole.brier, 1e-12);
  EXPECT_NEAR(pooled.log_loss_constant, whole.log_loss_constant, 1e-12);
  EXPECT_NEAR(pooled.brier_constant, whole.brier_constant, 1e-12);
  for (size_t k = 0; k < whole.bins.size(); ++k) {
    EXPECT_EQ(pooled.bins[k].count, whole.bins[k].count) << k;
    EXPECT_NEAR(pooled.bins[k].mean_predicted, whole.bins[k].mean_predicted, 1e-12) << k;
    EXPECT_NEAR(pooled.bins[k].observed_rate, whole.bins[k].observed_rate, 1e-12) << k;
  }
  EXPECT_EQ(PoolCalibrations({}).samples, 0);
}

TrackOutput Output(int id, double score, int hits) {
  TrackOutput t;
  t.id = id;
  t.box = Box3D{10, -1, 0, 4, 2, 1.5, 0};
  t.info.score = score;
  t.hits = hits;
  return t;
}

TEST(TrackConfidencePolicy, RescoresAndDropsTheImprobableKeepingTheOrder) {
  std::vector<TrackOutput> tracks = {Output(3, 0.9, 1), Output(2, 0.2, 10), Output(1, 0.6, 4)};
  TrackConfidenceParams off;
  std::vector<TrackOutput> unchanged = tracks;
  ApplyTrackConfidence(off, &unchanged);
  ASSERT_EQ(unchanged.size(), 3u);
  EXPECT_EQ(unchanged[0].info.score, 0.9);
  // p = sigmoid(log(1 + hits) - log 5): hits 1 -> 2/7, hits 10 -> 11/16, hits 4 -> 1/2.
  auto model = std::make_shared<TrackConfidenceModel>();
  model->weight[kLogHits] = 1;
  model->bias = -std::log(5.0);
  TrackConfidenceParams on{model, "test", 0.4};
  ApplyTrackConfidence(on, &tracks);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].id, 2);
  EXPECT_NEAR(tracks[0].info.score, 11.0 / 16, 1e-12);
  EXPECT_EQ(tracks[1].id, 1);
  EXPECT_NEAR(tracks[1].info.score, 0.5, 1e-12);
}

// hold_until_confirmed: a track is held back only until it first reaches the threshold, then
// output in every frame it is tracked (rescored all the same); an id that aged out leaves the set.
TEST(TrackConfidencePolicy, AConfirmedTrackStaysOutputWhileItIsTracked) {
  auto model = std::make_shared<TrackConfidenceModel>();
  model->weight[kLogHits] = 1;
  model->bias = -std::log(5.0);  // hits 1 -> 2/7, 4 -> 1/2, 10 -> 11/16
  TrackConfidenceParams hold{model, "test", 0.4};
  hold.hold_until_confirmed = true;
  std::unordered_set<int> confirmed;
  // Frame 1: track 7 (hits 4) passes, track 8 (hits 1) is held back.
  std::vector<TrackOutput> f1 = {Output(7, 0.5, 4), Output(8, 0.5, 1)};
  ApplyTrackConfidence(hold, &f1, &confirmed);
  ASSERT_EQ(f1.size(), 1u);
  EXPECT_EQ(f1[0].id, 7);
  EXPECT_EQ(confirmed, (std::unordered_set<int>{7}));
  // Frame 2: track 7 falls below (hits 1, as after a reset of its count): still output, with
  // its probability as the score; track 8 still below: still held back.
  std::vector<TrackOutput> f2 = {Output(7, 0.5, 1), Output(8, 0.5, 1)};
  ApplyTrackConfidence(hold, &f2, &confirmed);
  ASSERT_EQ(f2.size(), 1u);
  EXPECT_EQ(f2[0].id, 7);
  EXPECT_NEAR(f2[0].info.score, 2.0 / 7, 1e-12);
  // Without the hold the same frame leaves 7 out.
  std::vector<TrackOutput> per_frame = {Output(7, 0.5, 1)};
  ApplyTrackConfidence(TrackConfidenceParams{model, "test", 0.4}, &per_frame);
  EXPECT_TRUE(per_frame.empty());
  // Frame 3: track 7 aged out; it leaves the set.
  std::vector<TrackOutput> f3 = {Output(8, 0.5, 10)};
  ApplyTrackConfidence(hold, &f3, &confirmed);
  ASSERT_EQ(f3.size(), 1u);
  EXPECT_EQ(confirmed, (std::unordered_set<int>{8}));
}

TEST(TrackConfidenceFeatures, ComeFromTheTrackAndItsMeasurement) {
  TrackOutput t = Output(1, 0.7, 5);
  t.box.x = 3;
  t.box.z = 4;
  t.time_since_update = 1;
  t.age = 8;
  t.info.agents = 2;
  t.info.sigma[0] = 0.3;
  t.info.sigma[2] = 0.4;
  const TrackConfidenceFeatures f = FeaturesOf(t);
  EXPECT_EQ(f.hits, 5);
  EXPECT_EQ(f.time_since_update, 1);
  EXPECT_EQ(f.age, 8);
  EXPECT_EQ(f.agents, 2);
  EXPECT_EQ(f.score, 0.7);
  EXPECT_NEAR(f.centre_sigma, 0.5, 1e-12);
  EXPECT_NEAR(f.range, 5, 1e-12);
}

TEST(MatchTracksToTruth, IsAOneToOneMatchAtTheIouThreshold) {
  std::vector<TrackOutput> tracks = {Output(1, 0.5, 1), Output(2, 0.5, 1), Output(3, 0.5, 1)};
  tracks[1].box.x = 10.5;  // IoU 0.78 with the truth at 10 (shifted 0.5 m along its 4 m length)
  tracks[2].box.x = 40;    // nothing there
  const std::vector<Box3D> truth = {Box3D{10, -1, 0, 4, 2, 1.5, 0}};
  const std::vector<bool> m = MatchTracksToTruth(tracks, truth, 0.25);
  // One truth box: only the better of the two tracks on it is true.
  EXPECT_EQ(m, (std::vector<bool>{true, false, false}));
  EXPECT_EQ(MatchTracksToTruth(tracks, {}, 0.25), (std::vector<bool>{false, false, false}));
}

Detection Car(double x, double z, double score = 0.8) {
  Detection d;
  d.box = Box3D{x, -1.0, z, 4.0, 2.0, 1.5, 0};
  d.score = score;
  return d;
}

TEST(TrackBookkeeping, OutputsCarryHitsMissesAndAge) {
  Ab3dmotParams p;
  p.min_hits = 1;
  p.max_age = 3;
  Ab3dmotTracker tracker(p);
  std::vector<TrackOutput> out = tracker.Step({Car(10, 0)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].hits, 1);
  EXPECT_EQ(out[0].age, 0);
  EXPECT_EQ(out[0].time_since_update, 0);
  out = tracker.Step({Car(10.1, 0)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].hits, 2);
  EXPECT_EQ(out[0].age, 1);
  out = tracker.Step({});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].hits, 2);
  EXPECT_EQ(out[0].age, 2);
  EXPECT_EQ(out[0].time_since_update, 1);
}

// Two agents see the same car, a third box of the ego lies far away.
std::vector<AgentFrame> TwoAgentFrame() {
  std::vector<AgentFrame> frame(2);
  frame[0].detections = {Car(10, 5, 0.9), Car(40, 5, 0.4)};
  frame[1].detections = {Car(10.2, 5.1, 0.7)};
  return frame;
}

TEST(TrackConfidencePipeline, ClustersCountTheAgentsTheyFused) {
  CdkfParams p;
  p.tracker.min_hits = 1;
  CdkfPipeline pipeline(p);
  pipeline.Step(TwoAgentFrame());
  const std::vector<Detection>& m = pipeline.last_measurements();
  ASSERT_EQ(m.size(), 2u);
  int fused = 0, single = 0;
  for (const Detection& d : m) (d.agents == 2 ? fused : single) += 1;
  EXPECT_EQ(fused, 1);
  EXPECT_EQ(single, 1);
}

TEST(TrackConfidencePipeline, WithAModelTheOutputsAreRescoredAndFiltered) {
  CdkfParams off;
  off.tracker.min_hits = 1;
  CdkfParams on = off;
  auto model = std::make_shared<TrackConfidenceModel>();
  model->weight[kAgents] =
      3;  // standardized agents +-1: two agents p = sigmoid(3), one sigmoid(-3)
  model->mean[kAgents] = 1.5;
  model->scale[kAgents] = 0.5;
  on.confidence = {model, "test", 0.5};
  CdkfPipeline a(off), b(on);
  for (int f = 0; f < 4; ++f) {
    const std::vector<TrackOutput> all = a.Step(TwoAgentFrame());
    const std::vector<TrackOutput> kept = b.Step(TwoAgentFrame());
    std::vector<TrackOutput> expected = all;
    ApplyTrackConfidence(on.confidence, &expected);
    ASSERT_EQ(all.size(), 2u) << "frame " << f;
    ASSERT_EQ(kept.size(), 1u) << "frame " << f;
    EXPECT_EQ(kept[0].id, expected[0].id);
    EXPECT_EQ(kept[0].info.agents, 2);
    EXPECT_NEAR(kept[0].info.score, 1 / (1 + std::exp(-3.0)), 1e-12);
    EXPECT_EQ(kept[0].box.x, expected[0].box.x);
  }
}

}  // namespace
}  // namespace cdkf::tracker
