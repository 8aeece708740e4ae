// The paired bootstrap over sequences (cdkf/dataset/paired_bootstrap.h): closed forms (identical
// runs, a constant shift), seeded determinism, the resamples' shape, n/a values, the anchoring
// on a reported difference, and the evaluation document's per-sequence values and weights.
#include "cdkf/dataset/paired_bootstrap.h"

#include <gtest/gtest.h>

#include <numeric>

namespace cdkf::dataset {
namespace {

using nlohmann::json;

SequenceValues Values(std::vector<double> v, std::vector<double> w = {}) {
  if (w.empty()) w.assign(v.size(), 1.0);
  return {std::move(v), std::move(w)};
}

std::vector<std::vector<int>> Resamples(size_t n, uint64_t seed = 7, int count = 500) {
  BootstrapOptions o;
  o.seed = seed;
  o.resamples = count;
  return DrawResamples(n, o);
}

TEST(PairedBootstrapTest, IdenticalRunsGiveTheZeroInterval) {
  const SequenceValues a = Values({81.2, 64.0, 90.5, 70.25}, {120, 30, 400, 55});
  for (Combine c : {Combine::kSum, Combine::kWeightedMean}) {
    Result<DeltaInterval> d = PairedBootstrap(a, a, c, Resamples(4), 0.95);
    ASSERT_TRUE(d.ok()) << d.status().message();
    EXPECT_EQ(d->low, 0.0);
    EXPECT_EQ(d->high, 0.0);
    EXPECT_EQ(d->sample_delta, 0.0);
    EXPECT_EQ(d->resamples, 500);
  }
}

TEST(PairedBootstrapTest, AConstantShiftGivesAZeroWidthIntervalAtTheShift) {
  const std::vector<double> base = {81.25, 64.0, 90.5, 70.25, 12.0};
  std::vector<double> shifted;
  for (double v : base) shifted.push_back(v + 1.5);
  const std::vector<double> w = {120, 30, 400, 55, 9};
  Result<DeltaInterval> mean = PairedBootstrap(Values(base, w), Values(shifted, w),
                                               Combine::kWeightedMean, Resamples(5), 0.9);
  ASSERT_TRUE(mean.ok()) << mean.status().message();
  EXPECT_NEAR(mean->low, 1.5, 1e-12);
  EXPECT_NEAR(mean->high, 1.5, 1e-12);
  // A sum of counts: every resample draws 5 sequences, so the shift of the sum is 5 x 2.
  std::vector<double> counts = {10, 4, 0, 7, 3}, more;
  for (double v : counts) more.push_back(v + 2);
  Result<DeltaInterval> sum =
      PairedBootstrap(Values(counts), Values(more), Combine::kSum, Resamples(5), 0.95);
  ASSERT_TRUE(sum.ok()) << sum.status().message();
  EXPECT_EQ(sum->low, 10.0);
  EXPECT_EQ(sum->high, 10.0);
  EXPECT_EQ(sum->sample_delta, 10.0);
}

TEST(PairedBootstrapTest, TheSameSeedGivesTheSameResamplesAndInterval) {
  BootstrapOptions o;
  o.seed = 42;
  o.resamples = 200;
  const auto r1 = DrawResamples(6, o), r2 = DrawResamples(6, o);
  EXPECT_EQ(r1, r2);
  o.seed = 43;
  EXPECT_NE(DrawResamples(6, o), r1);
  for (const std::vector<int>& m : r1) {
    ASSERT_EQ(m.size(), 6u);
    EXPECT_EQ(std::accumulate(m.begin(), m.end(), 0), 6);
  }
  EXPECT_TRUE(DrawResamples(0, o).empty());
  const SequenceValues a = Values({1, 5, 2, 8, 3, 4}), b = Values({2, 4, 4, 9, 3, 7});
  Result<DeltaInterval> d1 = PairedBootstrap(a, b, Combine::kWeightedMean, r1, 0.95);
  Result<DeltaInterval> d2 = PairedBootstrap(a, b, Combine::kWeightedMean, r2, 0.95);
  ASSERT_TRUE(d1.ok() && d2.ok());
  EXPECT_EQ(d1->low, d2->low);
  EXPECT_EQ(d1->high, d2->high);
  EXPECT_LE(d1->low, d1->high);
  EXPECT_DOUBLE_EQ(d1->sample_delta, 1.0);  // means 23/6 and 29/6
  // A wider coverage gives a wider (or equal) interval.
  Result<DeltaInterval> wide = PairedBootstrap(a, b, Combine::kWeightedMean, r1, 0.99);
  Result<DeltaInterval> narrow = PairedBootstrap(a, b, Combine::kWeightedMean, r1, 0.5);
  EXPECT_LE(wide->low, narrow->low);
  EXPECT_GE(wide->high, narrow->high);
}

// Every sequence better: every resample's difference is positive, so the interval excludes 0.
TEST(PairedBootstrapTest, ARunBetterOnEverySequenceGetsAnIntervalAboveZero) {
  const SequenceValues a = Values({50, 60, 70}, {10, 20, 30});
  const SequenceValues b = Values({51, 62, 70.5}, {10, 20, 30});
  Result<DeltaInterval> d = PairedBootstrap(a, b, Combine::kWeightedMean, Resamples(3), 0.95);
  ASSERT_TRUE(d.ok());
  EXPECT_GT(d->low, 0);
  EXPECT_LE(d->high, 2.0 + 1e-12);
}

TEST(PairedBootstrapTest, TheIntervalIsAnchoredOnTheReportedDifference) {
  const SequenceValues a = Values({1, 5, 2, 8}), b = Values({2, 4, 4, 9});
  const auto r = Resamples(4);
  Result<DeltaInterval> plain = PairedBootstrap(a, b, Combine::kWeightedMean, r, 0.95);
  Result<DeltaInterval> anchored =
      PairedBootstrap(a, b, Combine::kWeightedMean, r, 0.95, plain->sample_delta + 0.25);
  ASSERT_TRUE(plain.ok() && anchored.ok());
  EXPECT_DOUBLE_EQ(anchored->low, plain->low + 0.25);
  EXPECT_DOUBLE_EQ(anchored->high, plain->high + 0.25);
}

TEST(PairedBootstrapTest, NotApplicableValuesDropResamplesAndZeroWeightsAddNothing) {
  // Sequence 1 has no value but weight 0 (no match): it adds nothing to a weighted mean.
  Result<DeltaInterval> d =
      PairedBootstrap(Values({10, NAN, 30}, {1, 0, 1}), Values({12, NAN, 32}, {1, 0, 1}),
                      Combine::kWeightedMean, Resamples(3), 0.95);
  ASSERT_TRUE(d.ok()) << d.status().message();
  // Only a resample that draws sequence 1 alone (about 1 in 27) has no weight: n/a.
  EXPECT_LT(d->resamples, 500);
  EXPECT_GT(d->resamples, 440);
  EXPECT_NEAR(d->low, 2, 1e-12);
  EXPECT_NEAR(d->high, 2, 1e-12);
  // With a weight it makes the resamples that draw it n/a; the others remain.
  d = PairedBootstrap(Values({10, NAN, 30}), Values({12, 5, 32}), Combine::kWeightedMean,
                      Resamples(3), 0.95);
  ASSERT_TRUE(d.ok());
  EXPECT_LT(d->resamples, 500);
  EXPECT_GT(d->resamples, 0);
  EXPECT_FALSE(std::isfinite(d->sample_delta));
  // Every value n/a: an error naming why.
  d = PairedBootstrap(Values({NAN}), Values({NAN}), Combine::kSum, Resamples(1), 0.95);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("n/a"), std::string::npos);
}

TEST(PairedBootstrapTest, MismatchedRunsAndBadOptionsAreRefusedNamingWhat) {
  Result<DeltaInterval> d =
      PairedBootstrap(Values({1, 2}), Values({1, 2, 3}), Combine::kSum, Resamples(2), 0.95);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("2 and 3 sequences"), std::string::npos);
  d = PairedBootstrap(Values({}), Values({}), Combine::kSum, {}, 0.95);
  EXPECT_FALSE(d.ok());
  BootstrapOptions o;
  o.resamples = 0;
  EXPECT_NE(CheckBootstrapOptions(o).message().find("--bootstrap 0"), std::string::npos);
  o = BootstrapOptions();
  o.confidence = 1;
  EXPECT_NE(CheckBootstrapOptions(o).message().find("--confidence"), std::string::npos);
  EXPECT_TRUE(CheckBootstrapOptions(BootstrapOptions()).ok());
}

TEST(PairedBootstrapTest, TheDocumentsValuesAndWeightsFollowTheRecombination) {
  const json per = {{"0000",
                     {{"3d",
                       {{"mota", 50.0},
                        {"precision", 80.0},
                        {"motp", 70.0},
                        {"ids", 3},
                        {"tp", 40},
                        {"fp", 10},
                        {"fn", 20}}}}},
                    {"0001", {{"3d", {{"mota", nullptr}, {"tp", 0}, {"fp", 0}, {"fn", 5}}}}}};
  const std::vector<std::string> seqs = {"0000", "0001", "0002"};
  SequenceValues mota = SequenceValuesOf(per, seqs, "3d", *FindMetric("mota"));
  EXPECT_EQ(mota.values[0], 50.0);
  EXPECT_TRUE(std::isnan(mota.values[1]));
  EXPECT_TRUE(std::isnan(mota.values[2]));  // no such sequence
  EXPECT_EQ(mota.weights[0], 60.0);         // tp + fn
  EXPECT_EQ(mota.weights[1], 5.0);
  EXPECT_EQ(SequenceValuesOf(per, seqs, "3d", *FindMetric("precision")).weights[0], 50.0);
  EXPECT_EQ(SequenceValuesOf(per, seqs, "3d", *FindMetric("motp")).weights[0], 40.0);
  EXPECT_EQ(SequenceValuesOf(per, seqs, "3d", *FindMetric("ids")).values[0], 3.0);
  EXPECT_EQ(RecombinationOf(*FindMetric("ids")).combine, Combine::kSum);
  EXPECT_EQ(RecombinationOf(*FindMetric("hota")).weight, Weight::kGroundTruth);
  EXPECT_TRUE(std::isnan(SequenceValuesOf(per, seqs, "ab3dmot", *FindMetric("mota")).values[0]));
}

}  // namespace
}  // namespace cdkf::dataset
