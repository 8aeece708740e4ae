// Tests of the Haar wavelet refinement (haar_wavelet.h): coefficients computed by hand, perfect
// reconstruction and energy preservation of the orthonormal transform, the soft threshold's
// closed forms, the per-level MAD threshold on a hand-built decomposition, comparison of
// HaarDenoise with a plain reference (extension, level reduction, cropping) on seeded random
// input, and denoising of noisy constants, slow ramps and steps.
#include "cdkf/smoothing/haar_wavelet.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace cdkf {
namespace {

constexpr double kSqrt2 = std::numbers::sqrt2;
constexpr double kTol = 1e-12;

// Formats a signal with full precision so that a failing input can be pasted back into a test.
std::string SignalToString(const std::vector<double>& x) {
  std::string s = "{";
  char buf[32];
  for (size_t i = 0; i < x.size(); ++i) {
    std::snprintf(buf, sizeof(buf), "%s%.17g", i == 0 ? "" : ", ", x[i]);
    s += buf;
  }
  return s + "}";
}

std::vector<double> RandomSignal(std::mt19937& rng, size_t n, double half_range = 50.0) {
  std::uniform_real_distribution<double> u(-half_range, half_range);
  std::vector<double> x(n);
  for (double& v : x) v = u(rng);
  return x;
}

double SumOfSquares(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v * v;
  return s;
}

double Rms(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / static_cast<double>(a.size()));
}

void ExpectNear(const std::vector<double>& actual, const std::vector<double>& expected,
                double tol) {
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t i = 0; i < actual.size(); ++i) {
    EXPECT_NEAR(actual[i], expected[i], tol) << "at index " << i;
  }
}

// The reference denoiser, written from the paper's description without sharing code with the
// implementation: reflect x[n-1], x[n-2], ... up to a multiple of 2^levels, transform with the
// textbook pairwise sums, threshold each level with lambda = alpha median|q| / 0.6745
// sqrt(2 log N) (median by full sort), invert, crop. `levels` is the depth actually used.
std::vector<double> ReferenceDenoise(const std::vector<double>& x, int levels, double alpha) {
  const size_t n = x.size();
  const size_t block = size_t{1} << levels;
  const size_t m = (n + block - 1) / block * block;
  std::vector<double> a = x;
  for (size_t i = 0; a.size() < m; ++i) a.push_back(x[n - 1 - i]);
  std::vector<std::vector<double>> details;
  for (int l = 0; l < levels; ++l) {
    std::vector<double> next, q;
    for (size_t i = 0; i + 1 < a.size(); i += 2) {
      next.push_back((a[i] + a[i + 1]) / kSqrt2);
      q.push_back((a[i] - a[i + 1]) / kSqrt2);
    }
    std::vector<double> mags;
    for (double v : q) mags.push_back(std::abs(v));
    std::sort(mags.begin(), mags.end());
    const size_t k = mags.size();
    const double median = k % 2 == 1 ? mags[k / 2] : 0.5 * (mags[k / 2 - 1] + mags[k / 2]);
    const double lambda =
        alpha * (median / 0.6745) * std::sqrt(2.0 * std::log(static_cast<double>(k)));
    for (double& v : q) {
      const double shrunk = std::abs(v) > lambda ? std::abs(v) - lambda : 0.0;
      v = v < 0 ? -shrunk : shrunk;
    }
    details.push_back(q);
    a = next;
  }
  for (int l = levels - 1; l >= 0; --l) {
    std::vector<double> finer;
    for (size_t i = 0; i < a.size(); ++i) {
      finer.push_back((a[i] + details[l][i]) / kSqrt2);
      finer.push_back((a[i] - details[l][i]) / kSqrt2);
    }
    a = finer;
  }
  a.resize(n);
  return a;
}

// ---------------------------------------------------------------------------------------------
// HaarForward / HaarInverse

TEST(HaarForwardTest, FourSampleCoefficientsByHand) {
  // x = {4, 2, 5, 3}:
  //   level 1: a = {6, 8} / sqrt2 = {3 sqrt2, 4 sqrt2}, q = {2, 2} / sqrt2 = {sqrt2, sqrt2}
  //   level 2: a = (3 sqrt2 + 4 sqrt2) / sqrt2 = 7,     q = (3 sqrt2 - 4 sqrt2) / sqrt2 = -1
  const std::vector<double> x = {4, 2, 5, 3};

  const HaarDecomposition d2 = HaarForward(x, 2);
  ExpectNear(d2.approximation, {7.0}, kTol);
  ASSERT_EQ(d2.levels.size(), 2u);
  ExpectNear(d2.levels[0].detail, {kSqrt2, kSqrt2}, kTol);
  ExpectNear(d2.levels[1].detail, {-1.0}, kTol);

  const HaarDecomposition d1 = HaarForward(x, 1);
  ExpectNear(d1.approximation, {3 * kSqrt2, 4 * kSqrt2}, kTol);
  ASSERT_EQ(d1.levels.size(), 1u);
  ExpectNear(d1.levels[0].detail, {kSqrt2, kSqrt2}, kTol);

  const HaarDecomposition d0 = HaarForward(x, 0);
  EXPECT_EQ(d0.approximation, x);
  EXPECT_TRUE(d0.levels.empty());

  ExpectNear(HaarInverse(d2), x, kTol);
  ExpectNear(HaarInverse(d1), x, kTol);
}

TEST(HaarForwardTest, LevelSizesHalveFinestFirst) {
  std::mt19937 rng(11);
  const HaarDecomposition d = HaarForward(RandomSignal(rng, 48), 4);
  ASSERT_EQ(d.levels.size(), 4u);
  EXPECT_EQ(d.levels[0].detail.size(), 24u);
  EXPECT_EQ(d.levels[1].detail.size(), 12u);
  EXPECT_EQ(d.levels[2].detail.size(), 6u);
  EXPECT_EQ(d.levels[3].detail.size(), 3u);
  EXPECT_EQ(d.approximation.size(), 3u);
}

TEST(HaarForwardTest, InverseReconstructsExactly) {
  std::mt19937 rng(12);
  for (int levels = 0; levels <= 5; ++levels) {
    const size_t block = size_t{1} << levels;
    for (size_t blocks = 1; blocks <= 5; ++blocks) {
      const std::vector<double> x = RandomSignal(rng, blocks * block);
      SCOPED_TRACE("levels " + std::to_string(levels) + ", x = " + SignalToString(x));
      ExpectNear(HaarInverse(HaarForward(x, levels)), x, kTol);
    }
  }
}

TEST(HaarForwardTest, PreservesEnergy) {
  // Orthonormality: the sum of squares of all coefficients equals that of the signal.
  std::mt19937 rng(13);
  for (int levels = 0; levels <= 5; ++levels) {
    const size_t block = size_t{1} << levels;
    for (size_t blocks = 1; blocks <= 5; ++blocks) {
      const std::vector<double> x = RandomSignal(rng, blocks * block);
      const HaarDecomposition d = HaarForward(x, levels);
      double energy = SumOfSquares(d.approximation);
      for (const HaarLevel& level : d.levels) energy += SumOfSquares(level.detail);
      const double expected = SumOfSquares(x);
      EXPECT_NEAR(energy, expected, 1e-12 * expected)
          << "levels " << levels << ", x = " << SignalToString(x);
    }
  }
}

TEST(HaarForwardDeathTest, RejectsLengthNotMultipleOfBlock) {
  EXPECT_DEATH(HaarForward({1, 2, 3, 4, 5, 6}, 2), "CDKF_CHECK");
}

TEST(HaarForwardDeathTest, InverseRejectsMismatchedDetailLength) {
  HaarDecomposition d;
  d.approximation = {1.0, 2.0};
  d.levels.push_back({{1.0}});
  EXPECT_DEATH(HaarInverse(d), "CDKF_CHECK");
}

// ---------------------------------------------------------------------------------------------
// SoftThreshold

TEST(SoftThresholdTest, ClosedForms) {
  EXPECT_DOUBLE_EQ(SoftThreshold(3.0, 1.0), 2.0);
  EXPECT_DOUBLE_EQ(SoftThreshold(-3.0, 1.0), -2.0);
  EXPECT_DOUBLE_EQ(SoftThreshold(0.5, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(SoftThreshold(-0.5, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(SoftThreshold(1.0, 1.0), 0.0);  // |q| == lambda is cut to 0
  EXPECT_DOUBLE_EQ(SoftThreshold(-1.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(SoftThreshold(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(SoftThreshold(0.0, 2.0), 0.0);
  EXPECT_DOUBLE_EQ(SoftThreshold(2.5, 0.0), 2.5);  // lambda 0 is the identity
  EXPECT_DOUBLE_EQ(SoftThreshold(-2.5, 0.0), -2.5);
  EXPECT_DOUBLE_EQ(SoftThreshold(1e6, 1e7), 0.0);
  EXPECT_TRUE(std::isnan(SoftThreshold(std::numeric_limits<double>::quiet_NaN(), 1.0)));
}

TEST(SoftThresholdTest, OddShrinkingAndOneLipschitz) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> q_dist(-10.0, 10.0);
  std::uniform_real_distribution<double> lambda_dist(0.0, 5.0);
  for (int i = 0; i < 1000; ++i) {
    const double q = q_dist(rng);
    const double p = q_dist(rng);
    const double lambda = lambda_dist(rng);
    const double s = SoftThreshold(q, lambda);
    EXPECT_DOUBLE_EQ(SoftThreshold(-q, lambda), -s) << "q " << q << ", lambda " << lambda;
    EXPECT_LE(std::abs(s), std::abs(q));
    EXPECT_TRUE(s == 0.0 || (s > 0) == (q > 0));  // never flips the sign
    EXPECT_NEAR(std::abs(s), std::max(std::abs(q) - lambda, 0.0), 1e-15);
    EXPECT_LE(std::abs(s - SoftThreshold(p, lambda)), std::abs(q - p) + 1e-15);
  }
}

// ---------------------------------------------------------------------------------------------
// HaarDenoise

TEST(HaarDenoiseTest, AlphaZeroReconstructsEveryLength) {
  std::mt19937 rng(31);
  for (size_t n = 4; n <= 64; ++n) {
    for (int levels = 1; levels <= 6; ++levels) {
      const std::vector<double> x = RandomSignal(rng, n);
      SCOPED_TRACE("n " + std::to_string(n) + ", levels " + std::to_string(levels) +
                   ", x = " + SignalToString(x));
      ExpectNear(HaarDenoise(x, levels, 0.0), x, kTol);
    }
  }
}

TEST(HaarDenoiseTest, OutputLengthEqualsInputLength) {
  std::mt19937 rng(32);
  for (size_t n = 0; n <= 70; ++n) {
    for (int levels = 1; levels <= 6; ++levels) {
      for (double alpha : {0.0, 0.5, 1.0, 3.0}) {
        EXPECT_EQ(HaarDenoise(RandomSignal(rng, n), levels, alpha).size(), n)
            << "n " << n << ", levels " << levels << ", alpha " << alpha;
      }
    }
  }
}

TEST(HaarDenoiseTest, ShortSignalsUnchanged) {
  std::mt19937 rng(33);
  for (size_t n = 0; n <= 3; ++n) {
    const std::vector<double> x = RandomSignal(rng, n);
    for (int levels = 1; levels <= 4; ++levels) {
      for (double alpha : {0.0, 1.0, 10.0}) EXPECT_EQ(HaarDenoise(x, levels, alpha), x);
    }
  }
}

TEST(HaarDenoiseTest, ConstantSignalUnchanged) {
  // Every detail coefficient is 0, so the MAD and every threshold are 0.
  for (size_t n = 4; n <= 40; ++n) {
    const std::vector<double> x(n, -37.25);
    for (int levels = 1; levels <= 5; ++levels) {
      SCOPED_TRACE("n " + std::to_string(n) + ", levels " + std::to_string(levels));
      ExpectNear(HaarDenoise(x, levels, 1.0), x, kTol);
      ExpectNear(HaarDenoise(x, levels, 4.0), x, kTol);
    }
  }
}

TEST(HaarDenoiseTest, NonFiniteWindowPassedThrough) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> x = {1, 2, nan, 4, 5, 6, 7, 8};
  const std::vector<double> y = HaarDenoise(x, 3, 1.0);
  ASSERT_EQ(y.size(), x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    if (std::isnan(x[i])) {
      EXPECT_TRUE(std::isnan(y[i]));
    } else {
      EXPECT_EQ(y[i], x[i]);
    }
  }
}

TEST(HaarDenoiseDeathTest, RejectsNegativeAlpha) {
  EXPECT_DEATH(HaarDenoise({1, 2, 3, 4}, 1, -1.0), "CDKF_CHECK");
}

// A 16-sample signal built from chosen coefficients (no extension needed at 3 levels): every
// level's threshold follows from its median |q| by hand, the even counts using the mean of the
// two middle values.
TEST(HaarDenoiseTest, ThresholdsEachLevelByItsOwnMad) {
  HaarDecomposition d;
  d.approximation = {10.0, 12.0};
  d.levels.push_back({{0.5, -0.2, 0.1, 0.3, -0.4, 2.0, 0.05, -0.15}});  // |q| median (0.2+0.3)/2
  d.levels.push_back({{1.0, -2.0, 3.0, -10.0}});                        // median (2+3)/2
  d.levels.push_back({{4.0, -2.0}});                                    // median (2+4)/2
  const double medians[] = {0.25, 2.5, 3.0};
  const std::vector<double> x = HaarInverse(d);
  ASSERT_EQ(x.size(), 16u);

  for (double alpha : {0.3, 0.5, 1.0}) {
    SCOPED_TRACE("alpha " + std::to_string(alpha));
    const HaarDecomposition out = HaarForward(HaarDenoise(x, 3, alpha), 3);
    ExpectNear(out.approximation, d.approximation, 1e-12);  // never thresholded
    ASSERT_EQ(out.levels.size(), 3u);
    for (int l = 0; l < 3; ++l) {
      const std::vector<double>& q = d.levels[l].detail;
      const double lambda =
          alpha * medians[l] / 0.6745 * std::sqrt(2.0 * std::log(static_cast<double>(q.size())));
      std::vector<double> expected;
      for (double v : q) expected.push_back(SoftThreshold(v, lambda));
      SCOPED_TRACE("level " + std::to_string(l + 1) + ", lambda " + std::to_string(lambda));
      ExpectNear(out.levels[l].detail, expected, 1e-12);
    }
  }
  // alpha = 1 at the coarsest level: lambda = 3 / 0.6745 sqrt(2 log 2) = 5.24 > 4, both cut.
  const HaarDecomposition out = HaarForward(HaarDenoise(x, 3, 1.0), 3);
  ExpectNear(out.levels[2].detail, {0.0, 0.0}, 1e-12);
}

// Levels are reduced until the coarsest level of the extended signal keeps two detail
// coefficients: ceil(n / 2^L) >= 2.
TEST(HaarDenoiseTest, LevelsReducedForShortWindows) {
  struct Case {
    size_t n;
    int requested;
    int used;
  };
  const Case cases[] = {{4, 1, 1},  {4, 3, 1},  {5, 3, 2},  {6, 2, 2},  {7, 3, 2},
                        {8, 3, 2},  {9, 3, 3},  {12, 3, 3}, {16, 3, 3}, {16, 5, 3},
                        {17, 5, 4}, {20, 3, 3}, {33, 6, 5}, {64, 6, 5}, {65, 6, 6}};
  std::mt19937 rng(41);
  for (const Case& c : cases) {
    for (int trial = 0; trial < 5; ++trial) {
      const std::vector<double> x = RandomSignal(rng, c.n);
      SCOPED_TRACE("n " + std::to_string(c.n) + ", requested " + std::to_string(c.requested) +
                   ", x = " + SignalToString(x));
      const std::vector<double> y = HaarDenoise(x, c.requested, 1.0);
      ExpectNear(y, ReferenceDenoise(x, c.used, 1.0), 1e-10);
      ExpectNear(y, HaarDenoise(x, c.used, 1.0), 0.0);
    }
  }
}

TEST(HaarDenoiseTest, LengthFiveWithThreeLevelsUsesTwo) {
  // 3 levels would pad 5 samples to 8 and leave one level-3 coefficient (sqrt(2 log 1) = 0, an
  // unthresholded level). Two levels pad to {x0..x4, x4, x3, x2} and keep two per level.
  const std::vector<double> x = {0.0, 1.0, 0.2, 1.1, 0.1};
  const std::vector<double> y = HaarDenoise(x, 3, 1.0);
  ExpectNear(y, HaarDenoise(x, 2, 1.0), 0.0);
  ExpectNear(y, ReferenceDenoise(x, 2, 1.0), 1e-12);
  // Different from a single level: the second level is thresholded too.
  const std::vector<double> one = HaarDenoise(x, 1, 1.0);
  double diff = 0.0;
  for (size_t i = 0; i < x.size(); ++i) diff = std::max(diff, std::abs(one[i] - y[i]));
  EXPECT_GT(diff, 1e-3);
}

TEST(HaarDenoiseTest, MatchesReferenceOnRandomSignals) {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> n_dist(4, 40);
  std::uniform_int_distribution<int> levels_dist(1, 4);
  for (int trial = 0; trial < 300; ++trial) {
    const size_t n = n_dist(rng);
    int used = levels_dist(rng);
    const int requested = used;
    while (used > 0 && (n + (size_t{1} << used) - 1) >> used < 2) --used;
    for (double alpha : {0.5, 1.0, 2.0}) {
      const std::vector<double> x = RandomSignal(rng, n);
      SCOPED_TRACE("requested " + std::to_string(requested) + ", alpha " + std::to_string(alpha) +
                   ", x = " + SignalToString(x));
      ExpectNear(HaarDenoise(x, requested, alpha), ReferenceDenoise(x, used, alpha), 1e-10);
    }
  }
}

// Noise sigma 0.3 around a constant: the window is pure noise, the universal threshold removes
// most of it.
TEST(HaarDenoiseTest, NoisyConstantIsDenoised) {
  for (size_t n : {16, 20}) {
    double out_rms = 0.0, noise_rms = 0.0;
    constexpr int kSeeds = 200;
    for (int seed = 0; seed < kSeeds; ++seed) {
      std::mt19937 rng(1000 + seed);
      std::normal_distribution<double> noise(0.0, 0.3);
      const std::vector<double> clean(n, 4.0);
      std::vector<double> x = clean;
      for (double& v : x) v += noise(rng);
      out_rms += Rms(HaarDenoise(x, 3, 1.0), clean);
      noise_rms += Rms(x, clean);
    }
    EXPECT_LT(out_rms, 0.6 * noise_rms) << "n " << n;
  }
}

// A ramp whose slope is small against the noise (0.05 per sample, sigma 0.3). The Haar detail
// coefficients of a ramp are not sparse: the MAD of a steep ramp measures the slope, not the
// noise, and the soft threshold then removes the trend (see the report on slope 1 per sample).
TEST(HaarDenoiseTest, SlowNoisyRampIsDenoised) {
  for (size_t n : {16, 20}) {
    double out_rms = 0.0, noise_rms = 0.0;
    constexpr int kSeeds = 200;
    for (int seed = 0; seed < kSeeds; ++seed) {
      std::mt19937 rng(2000 + seed);
      std::normal_distribution<double> noise(0.0, 0.3);
      std::vector<double> clean(n), x(n);
      for (size_t i = 0; i < n; ++i) {
        clean[i] = 3.0 + 0.05 * static_cast<double>(i);
        x[i] = clean[i] + noise(rng);
      }
      out_rms += Rms(HaarDenoise(x, 3, 1.0), clean);
      noise_rms += Rms(x, clean);
    }
    EXPECT_LT(out_rms, 0.7 * noise_rms) << "n " << n;
  }
}

// A noise-free step of 5 at any position is kept when the coarsest level has three or more
// coefficients (n = 20, 21, 24 at 3 levels): at most one of them is nonzero, so its median and
// threshold are 0. In a 16-sample window the coarsest level has only two coefficients and
// lambda = alpha mean|q| / 0.6745 sqrt(2 log 2) >= 0.87 max|q| at alpha 1: a step that puts
// energy there (anywhere but the block boundary k = 8) is blurred, e.g. a step at k = 4 keeps a
// jump of 0.64 and a step at k >= 9 moves the last sample by about 1.6. Only k = 8 is checked
// for n = 16.
TEST(HaarDenoiseTest, StepIsKept) {
  struct Window {
    size_t n;
    size_t first_step;
    size_t last_step;
  };
  for (const Window& w :
       {Window{16, 8, 8}, Window{20, 1, 19}, Window{21, 1, 20}, Window{24, 1, 23}}) {
    for (size_t k = w.first_step; k <= w.last_step; ++k) {
      std::vector<double> x(w.n, 1.0);
      for (size_t i = k; i < w.n; ++i) x[i] += 5.0;
      SCOPED_TRACE("x = " + SignalToString(x));
      const std::vector<double> y = HaarDenoise(x, 3, 1.0);
      EXPECT_GT(y[k] - y[k - 1], 4.0);
      EXPECT_NEAR(y.back(), x.back(), 0.5);
    }
  }
}

TEST(HaarDenoiseTest, NoisyStepAtWindowMiddleIsKept) {
  for (size_t n : {16, 20}) {
    const size_t k = 8;
    for (int seed = 0; seed < 200; ++seed) {
      std::mt19937 rng(3000 + seed);
      std::normal_distribution<double> noise(0.0, 0.1);
      std::vector<double> clean(n, 1.0), x(n);
      for (size_t i = k; i < n; ++i) clean[i] += 5.0;
      for (size_t i = 0; i < n; ++i) x[i] = clean[i] + noise(rng);
      SCOPED_TRACE("x = " + SignalToString(x));
      const std::vector<double> y = HaarDenoise(x, 3, 1.0);
      double jump = 0.0;
      for (size_t i = k - 2; i <= k + 1; ++i) jump = std::max(jump, y[i + 1] - y[i]);
      EXPECT_GT(jump, 4.0);
      EXPECT_NEAR(y.back(), clean.back(), 0.5);
    }
  }
}

// HaarDenoise written out with the public building blocks (the general, heap-based path): the
// stack-based path that serves every track window must give the same bits.
std::vector<double> GeneralPathDenoise(const std::vector<double>& x, int levels, double alpha) {
  const size_t n = x.size();
  if (n < 4) return x;
  int depth = std::min(levels, 30);
  while (depth > 0 && (n + (size_t{1} << depth) - 1) / (size_t{1} << depth) < 2) --depth;
  if (depth == 0) return x;
  const size_t block = size_t{1} << depth, m = (n + block - 1) / block * block;
  std::vector<double> ext(x);
  for (size_t i = n; i < m; ++i) {
    const size_t k = i % (2 * n);
    ext.push_back(k < n ? x[k] : x[2 * n - 1 - k]);
  }
  HaarDecomposition d = HaarForward(ext, depth);
  if (alpha > 0) {
    for (HaarLevel& level : d.levels) {
      std::vector<double> a;
      for (double q : level.detail) a.push_back(std::abs(q));
      std::sort(a.begin(), a.end());
      const size_t mid = a.size() / 2;
      const double med = a.size() % 2 ? a[mid] : 0.5 * (a[mid - 1] + a[mid]);
      const double lambda = alpha * (med / 0.6745) *
                            std::sqrt(2.0 * std::log(static_cast<double>(level.detail.size())));
      for (double& q : level.detail) q = SoftThreshold(q, lambda);
    }
  }
  std::vector<double> out = HaarInverse(d);
  out.resize(n);
  return out;
}

TEST(HaarDenoiseTest, ShortWindowsGiveTheGeneralPathsBits) {
  std::mt19937 rng(17);
  std::normal_distribution<double> noise(0, 0.3);
  for (size_t n : {4u, 5u, 7u, 8u, 9u, 16u, 23u, 40u, 64u, 65u, 100u}) {
    for (int levels : {1, 2, 3, 5}) {
      for (double alpha : {0.0, 0.25, 1.0}) {
        std::vector<double> x(n);
        for (size_t i = 0; i < n; ++i) x[i] = 0.1 * static_cast<double>(i) + noise(rng);
        const std::vector<double> got = HaarDenoise(x, levels, alpha);
        const std::vector<double> want = GeneralPathDenoise(x, levels, alpha);
        ASSERT_EQ(got.size(), want.size());
        for (size_t i = 0; i < n; ++i)
          EXPECT_EQ(got[i], want[i]) << "n " << n << " levels " << levels << " alpha " << alpha;
        EXPECT_EQ(HaarDenoiseLast(x, levels, alpha), want.back()) << "n " << n;
      }
    }
  }
}

}  // namespace
}  // namespace cdkf
