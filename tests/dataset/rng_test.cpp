// Rng: reproducibility, golden streams, and the distributions' moments on seeded draws.
#include "cdkf/dataset/rng.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <tuple>
#include <vector>

namespace cdkf::dataset {
namespace {

constexpr int kDraws = 1000000;

// Pearson's chi-square statistic of observed bucket counts against equal expected counts.
double ChiSquare(const std::vector<int64_t>& counts, double total) {
  const double expected = total / static_cast<double>(counts.size());
  double chi2 = 0;
  for (int64_t c : counts)
    chi2 += (static_cast<double>(c) - expected) * (static_cast<double>(c) - expected) / expected;
  return chi2;
}

// A generous bound for a chi-square with `dof` degrees of freedom: mean + 6 standard deviations.
// With fixed seeds the statistic is deterministic; the bound only has to catch real bias.
double ChiSquareBound(int dof) { return dof + 6.0 * std::sqrt(2.0 * dof); }

struct Moments {
  double mean = 0, var = 0;
};

template <typename Draw>
Moments MomentsOf(int n, Draw draw) {
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = draw();
    sum += x;
    sum2 += x * x;
  }
  Moments m;
  m.mean = sum / n;
  m.var = sum2 / n - m.mean * m.mean;
  return m;
}

TEST(RngTest, SameSeedGivesIdenticalStreams) {
  for (uint64_t seed : {0ULL, 1ULL, 42ULL, 0xFFFFFFFFFFFFFFFFULL}) {
    Rng a(seed), b(seed);
    Rng c = Rng::Stream(seed, 5), d = Rng::Stream(seed, 5);
    for (int i = 0; i < 10000; ++i) {
      ASSERT_EQ(a.NextU64(), b.NextU64()) << "seed " << seed << " draw " << i;
      ASSERT_EQ(c.NextU64(), d.NextU64()) << "seed " << seed << " stream 5 draw " << i;
    }
    // Mixed distribution calls consume the same draws too (Normal keeps a spare).
    for (int i = 0; i < 1000; ++i) {
      ASSERT_EQ(a.Normal(), b.Normal()) << "seed " << seed << " draw " << i;
      ASSERT_EQ(a.Poisson(2.5), b.Poisson(2.5)) << "seed " << seed << " draw " << i;
      ASSERT_EQ(a.UniformInt(-3, 9), b.UniformInt(-3, 9)) << "seed " << seed << " draw " << i;
    }
  }
}

TEST(RngTest, CopyContinuesTheSameStreamIndependently) {
  Rng a(9);
  a.NextU64();
  a.Normal();  // leaves a spare normal in the state
  Rng b = a;
  EXPECT_EQ(a.Normal(), b.Normal());
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.NextU64(), b.NextU64()) << "draw " << i;
  a.NextU64();  // advancing one leaves the other where it was
  Rng c = b;
  c.NextU64();
  EXPECT_EQ(a.NextU64(), c.NextU64());
}

TEST(RngTest, DifferentSeedsAndStreamsGiveDifferentStreams) {
  // The first four outputs identify a stream; none of these may coincide.
  std::set<std::tuple<uint64_t, uint64_t, uint64_t, uint64_t>> seen;
  auto add = [&seen](Rng r, const std::string& what) {
    const uint64_t a = r.NextU64(), b = r.NextU64(), c = r.NextU64(), d = r.NextU64();
    EXPECT_TRUE(seen.insert({a, b, c, d}).second) << what << " repeats an earlier stream";
  };
  for (uint64_t seed = 0; seed < 1000; ++seed) add(Rng(seed), "Rng(" + std::to_string(seed) + ")");
  for (uint64_t s = 0; s < 1000; ++s) {
    add(Rng::Stream(7, s), "Stream(7, " + std::to_string(s) + ")");
    add(Rng::Stream(8, s), "Stream(8, " + std::to_string(s) + ")");
  }
  // Neighbouring seeds also differ in most bits, not just in the low ones.
  Rng x(100), y(101);
  int differing_bits = 0;
  for (int i = 0; i < 64; ++i) differing_bits += std::popcount(x.NextU64() ^ y.NextU64());
  EXPECT_GT(differing_bits, 64 * 32 - 300);
  EXPECT_LT(differing_bits, 64 * 32 + 300);
}

// Golden outputs: these pin the exact algorithm (SplitMix64 seeding, the stream mixing constant,
// xoshiro256**), which is what makes a seed reproduce the same scene on any machine. If they
// change, every generated data set changes: regenerate data/sample in the same commit.
TEST(RngTest, GoldenFirstOutputs) {
  Rng a(42);
  const uint64_t want_a[] = {0x15780b2e0c2ec716ULL, 0x6104d9866d113a7eULL, 0xae17533239e499a1ULL,
                             0xecb8ad4703b360a1ULL};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(a.NextU64(), want_a[i]) << "Rng(42) output " << i;
  Rng b = Rng::Stream(7, 3);
  const uint64_t want_b[] = {0x7e08742ebb9020aaULL, 0x1366513cdde637f8ULL, 0xbc0b68ab07c0f96dULL,
                             0xd623bb168fc1f9b6ULL};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.NextU64(), want_b[i]) << "Stream(7, 3) output " << i;
}

TEST(RngTest, UniformIsInUnitIntervalWithFlatBuckets) {
  Rng rng(2024);
  constexpr int kBuckets = 100;
  std::vector<int64_t> counts(kBuckets, 0);
  double sum = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double u = rng.Uniform();
    ASSERT_TRUE(u >= 0.0 && u < 1.0) << "draw " << i << " = " << u;
    sum += u;
    ++counts[static_cast<int>(u * kBuckets)];
  }
  EXPECT_NEAR(sum / kDraws, 0.5, 0.005);
  const double chi2 = ChiSquare(counts, kDraws);
  EXPECT_LT(chi2, ChiSquareBound(kBuckets - 1)) << "seed 2024";
  EXPECT_GT(chi2, 0.0);
}

TEST(RngTest, UniformRangeStaysInHalfOpenInterval) {
  Rng rng(11);
  double lo_seen = 1e9, hi_seen = -1e9;
  for (int i = 0; i < 100000; ++i) {
    const double x = rng.Uniform(-2.5, 7.5);
    ASSERT_TRUE(x >= -2.5 && x < 7.5) << "draw " << i << " = " << x;
    lo_seen = std::min(lo_seen, x);
    hi_seen = std::max(hi_seen, x);
  }
  EXPECT_LT(lo_seen, -2.49);
  EXPECT_GT(hi_seen, 7.49);
}

TEST(RngTest, UniformIntCoversZeroToNUniformly) {
  for (uint64_t n : {7ULL, 1000ULL}) {
    Rng rng(300 + n);
    std::vector<int64_t> counts(n, 0);
    for (int i = 0; i < kDraws; ++i) {
      const uint64_t k = rng.UniformInt(n);
      ASSERT_LT(k, n) << "n = " << n << " draw " << i;
      ++counts[k];
    }
    for (uint64_t k = 0; k < n; ++k) EXPECT_GT(counts[k], 0) << "n = " << n << " never gave " << k;
    EXPECT_LT(ChiSquare(counts, kDraws), ChiSquareBound(static_cast<int>(n) - 1))
        << "n = " << n << " seed " << 300 + n;
  }
  Rng rng(5);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(rng.UniformInt(uint64_t{1}), 0u);
  // A bound just above 2^63 rejects almost half of the raw draws; results stay below it.
  const uint64_t big = (uint64_t{1} << 63) + 12345;
  for (int i = 0; i < 1000; ++i) ASSERT_LT(rng.UniformInt(big), big) << "draw " << i;
}

TEST(RngTest, UniformIntWithBoundsIsInclusive) {
  Rng rng(77);
  std::vector<int64_t> counts(7, 0);
  for (int i = 0; i < 70000; ++i) {
    const int k = rng.UniformInt(-3, 3);
    ASSERT_TRUE(k >= -3 && k <= 3) << "draw " << i << " = " << k;
    ++counts[k + 3];
  }
  for (int k = 0; k < 7; ++k) EXPECT_GT(counts[k], 9000) << "value " << k - 3;
  for (int i = 0; i < 100; ++i) ASSERT_EQ(rng.UniformInt(4, 4), 4);
  bool saw_lo = false, saw_hi = false;
  for (int i = 0; i < 1000; ++i) {
    const int k = rng.UniformInt(10, 11);
    ASSERT_TRUE(k == 10 || k == 11) << k;
    saw_lo |= k == 10;
    saw_hi |= k == 11;
  }
  EXPECT_TRUE(saw_lo && saw_hi);
  for (int i = 0; i < 10000; ++i) {
    const int k = rng.UniformInt(-1000000000, 1000000000);
    ASSERT_TRUE(k >= -1000000000 && k <= 1000000000) << k;
  }
}

TEST(RngTest, NormalHasUnitMomentsAndGaussianTails) {
  Rng rng(31);
  double sum = 0, sum2 = 0;
  int64_t beyond_two = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double z = rng.Normal();
    ASSERT_TRUE(std::isfinite(z)) << "draw " << i;
    sum += z;
    sum2 += z * z;
    if (std::abs(z) > 2.0) ++beyond_two;
  }
  const double mean = sum / kDraws;
  const double sd = std::sqrt(sum2 / kDraws - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.01) << "seed 31";
  EXPECT_NEAR(sd, 1.0, 0.01) << "seed 31";
  EXPECT_NEAR(static_cast<double>(beyond_two) / kDraws, 0.0455, 0.003) << "seed 31";

  Rng shifted(32);
  const Moments m = MomentsOf(kDraws, [&shifted] { return shifted.Normal(3.0, 0.5); });
  EXPECT_NEAR(m.mean, 3.0, 0.005) << "seed 32";
  EXPECT_NEAR(std::sqrt(m.var), 0.5, 0.005) << "seed 32";
}

TEST(RngTest, BernoulliFrequencyMatchesP) {
  Rng rng(41);
  int64_t hits = 0;
  for (int i = 0; i < kDraws; ++i) hits += rng.Bernoulli(0.3) ? 1 : 0;
  EXPECT_NEAR(static_cast<double>(hits) / kDraws, 0.3, 0.003) << "seed 41";
  for (int i = 0; i < 10000; ++i) {
    ASSERT_FALSE(rng.Bernoulli(0.0));
    ASSERT_TRUE(rng.Bernoulli(1.0));
  }
}

TEST(RngTest, PoissonMeanAndVarianceEqualLambda) {
  for (double lambda : {0.0, 0.5, 2.5, 10.0}) {
    Rng rng(static_cast<uint64_t>(lambda * 10) + 500);
    int64_t zeros = 0;
    const Moments m = MomentsOf(kDraws, [&] {
      const int k = rng.Poisson(lambda);
      EXPECT_GE(k, 0);
      zeros += k == 0 ? 1 : 0;
      return static_cast<double>(k);
    });
    // Standard errors: mean sqrt(l / N), variance sqrt((2 l^2 + l) / N); allow 6 of them.
    const double mean_tol = 6 * std::sqrt(lambda / kDraws) + 1e-12;
    const double var_tol = 6 * std::sqrt((2 * lambda * lambda + lambda) / kDraws) + 1e-12;
    EXPECT_NEAR(m.mean, lambda, mean_tol) << "lambda = " << lambda;
    EXPECT_NEAR(m.var, lambda, var_tol) << "lambda = " << lambda;
    EXPECT_NEAR(static_cast<double>(zeros) / kDraws, std::exp(-lambda), 0.003)
        << "P(0), lambda = " << lambda;
  }
}

}  // namespace
}  // namespace cdkf::dataset
