// det_math.h against libm: agreement on seeded random inputs over the generator's ranges,
// identities, edge cases, and golden bit patterns that pin the arithmetic.
#include "cdkf/dataset/det_math.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <string>

namespace cdkf::dataset {
namespace {

constexpr int kSamples = 100000;
constexpr double kTol = 1e-14;

// Portable seeded inputs: std::mt19937_64's raw output is specified by the standard, its
// distributions are not, so the doubles are formed here.
class Inputs {
 public:
  explicit Inputs(uint64_t seed) : gen_(seed) {}
  double Unit() { return static_cast<double>(gen_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double In(double lo, double hi) { return lo + (hi - lo) * Unit(); }
  // Log-uniform in [2^lo_exp, 2^hi_exp): a mantissa in [1, 2) times a uniform power of two.
  double LogUniform(int lo_exp, int hi_exp) {
    const int e = lo_exp + static_cast<int>(gen_() % static_cast<uint64_t>(hi_exp - lo_exp));
    return std::ldexp(1.0 + Unit(), e);
  }
  bool Coin() { return (gen_() >> 63) != 0; }

 private:
  std::mt19937_64 gen_;
};

std::string Show(double x) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g (%a)", x, x);
  return buf;
}

// The largest error seen and where (x, and y for two-argument functions).
struct MaxError {
  double err = 0;
  double x = 0, y = 0;
  bool two_args = false;
  void Add(double e, double at_x) {
    if (!(e <= err)) {  // also catches NaN
      err = e;
      x = at_x;
    }
  }
  void Add(double e, double at_y, double at_x) {
    two_args = true;
    if (!(e <= err)) {
      err = e;
      y = at_y;
      x = at_x;
    }
  }
  std::string Where() const {
    return two_args ? "y = " + Show(y) + ", x = " + Show(x) : "x = " + Show(x);
  }
};

void Report(const char* what, const MaxError& m) {
  std::printf("[ max err  ] %-32s %.3g at %s\n", what, m.err, m.Where().c_str());
  ::testing::Test::RecordProperty(what, Show(m.err));
}

// Error scaled by max(1, |reference|): absolute for small results, relative for large ones.
double ScaledError(double got, double want) {
  return std::abs(got - want) / std::max(1.0, std::abs(want));
}

double RelError(double got, double want) { return std::abs(got - want) / std::abs(want); }

MaxError CompareOnRange(const std::function<double(double)>& det,
                        const std::function<double(double)>& ref, double lo, double hi,
                        uint64_t seed) {
  Inputs in(seed);
  MaxError m;
  for (int i = 0; i < kSamples; ++i) {
    const double x = in.In(lo, hi);
    m.Add(ScaledError(det(x), ref(x)), x);
  }
  return m;
}

TEST(DetMathTest, SinMatchesLibmOnGeneratorRanges) {
  const auto det = [](double x) { return DetSin(x); };
  const auto ref = [](double x) { return std::sin(x); };
  const MaxError narrow = CompareOnRange(det, ref, -50, 50, 1);
  const MaxError wide = CompareOnRange(det, ref, -1e4, 1e4, 2);
  Report("DetSin [-50, 50] abs", narrow);
  Report("DetSin [-1e4, 1e4] abs", wide);
  EXPECT_LE(narrow.err, kTol) << narrow.Where();
  EXPECT_LE(wide.err, kTol) << wide.Where();
}

TEST(DetMathTest, CosMatchesLibmOnGeneratorRanges) {
  const auto det = [](double x) { return DetCos(x); };
  const auto ref = [](double x) { return std::cos(x); };
  const MaxError narrow = CompareOnRange(det, ref, -50, 50, 3);
  const MaxError wide = CompareOnRange(det, ref, -1e4, 1e4, 4);
  Report("DetCos [-50, 50] abs", narrow);
  Report("DetCos [-1e4, 1e4] abs", wide);
  EXPECT_LE(narrow.err, kTol) << narrow.Where();
  EXPECT_LE(wide.err, kTol) << wide.Where();
}

TEST(DetMathTest, SinIsRelativelyAccurateNearZero) {
  Inputs in(5);
  MaxError m;
  for (int i = 0; i < kSamples; ++i) {
    const double x = (in.Coin() ? 1 : -1) * in.LogUniform(-60, 0);
    m.Add(RelError(DetSin(x), std::sin(x)), x);
  }
  Report("DetSin |x| in [2^-60, 1) rel", m);
  EXPECT_LE(m.err, kTol) << m.Where();
}

TEST(DetMathTest, SinSquaredPlusCosSquaredIsOne) {
  Inputs in(6);
  MaxError m;
  for (int i = 0; i < kSamples; ++i) {
    const double x = i % 2 == 0 ? in.In(-50, 50) : in.In(-1e4, 1e4);
    const double s = DetSin(x), c = DetCos(x);
    m.Add(std::abs(s * s + c * c - 1.0), x);
  }
  Report("DetSin^2 + DetCos^2 - 1", m);
  EXPECT_LE(m.err, 1e-15) << m.Where();
}

TEST(DetMathTest, SinCosEqualsSinAndCosBitForBit) {
  Inputs in(7);
  for (int i = 0; i < kSamples; ++i) {
    const double x = i % 2 == 0 ? in.In(-50, 50) : in.In(-1e4, 1e4);
    double s = 0, c = 0;
    DetSinCos(x, &s, &c);
    ASSERT_EQ(std::bit_cast<uint64_t>(s), std::bit_cast<uint64_t>(DetSin(x))) << Show(x);
    ASSERT_EQ(std::bit_cast<uint64_t>(c), std::bit_cast<uint64_t>(DetCos(x))) << Show(x);
  }
}

TEST(DetMathTest, Atan2MatchesLibmInAllQuadrants) {
  Inputs in(8);
  MaxError uniform, scaled;
  for (int i = 0; i < kSamples; ++i) {
    const double y = in.In(-100, 100), x = in.In(-100, 100);
    uniform.Add(ScaledError(DetAtan2(y, x), std::atan2(y, x)), y, x);
  }
  // Wide magnitude ratios, so both branches (|y| <= |x| and |y| > |x|) see tiny and huge t.
  for (int i = 0; i < kSamples; ++i) {
    const double y = (in.Coin() ? 1 : -1) * in.LogUniform(-40, 40);
    const double x = (in.Coin() ? 1 : -1) * in.LogUniform(-40, 40);
    scaled.Add(ScaledError(DetAtan2(y, x), std::atan2(y, x)), y, x);
  }
  Report("DetAtan2 [-100, 100]^2", uniform);
  Report("DetAtan2 log-uniform 2^+-40", scaled);
  EXPECT_LE(uniform.err, kTol) << uniform.Where();
  EXPECT_LE(scaled.err, kTol) << scaled.Where();
}

TEST(DetMathTest, Atan2OnAxesAndAtTheOrigin) {
  for (double r : {1e-300, 1e-10, 0.5, 1.0, 3.0, 1e10, 1e300}) {
    EXPECT_EQ(DetAtan2(0.0, r), 0.0) << Show(r);
    EXPECT_NEAR(DetAtan2(r, 0.0), kDetPi / 2, 1e-15) << Show(r);
    EXPECT_NEAR(DetAtan2(-r, 0.0), -kDetPi / 2, 1e-15) << Show(r);
    EXPECT_NEAR(DetAtan2(r, 0.0), std::atan2(r, 0.0), 1e-15) << Show(r);
    EXPECT_NEAR(DetAtan2(-r, -0.0), std::atan2(-r, -0.0), 1e-15) << Show(r);
    // The documented range is (-pi, pi]: on the negative x axis both signed zeros give +pi.
    // (std::atan2(-0.0, x < 0) is -pi; the generator relies on the documented contract.)
    EXPECT_NEAR(DetAtan2(0.0, -r), kDetPi, 1e-15) << Show(r);
    EXPECT_NEAR(DetAtan2(-0.0, -r), kDetPi, 1e-15) << Show(r);
    EXPECT_GT(DetAtan2(-0.0, -r), 0.0) << Show(r);
    // Diagonals.
    EXPECT_NEAR(DetAtan2(r, r), kDetPi / 4, 1e-15) << Show(r);
    EXPECT_NEAR(DetAtan2(-r, -r), -3 * kDetPi / 4, 1e-15) << Show(r);
  }
  for (double y : {0.0, -0.0})
    for (double x : {0.0, -0.0}) EXPECT_EQ(DetAtan2(y, x), 0.0) << "y = " << y << " x = " << x;
}

TEST(DetMathTest, Atan2StaysInPrincipalRange) {
  Inputs in(9);
  for (int i = 0; i < kSamples; ++i) {
    const double y = in.In(-1, 1), x = in.In(-1, 1);
    const double a = DetAtan2(y, x);
    ASSERT_TRUE(a > -kDetPi && a <= kDetPi) << "y = " << Show(y) << " x = " << Show(x);
  }
}

TEST(DetMathTest, LogMatchesLibmLogUniformOverTheDoubleRange) {
  Inputs in(10);
  MaxError m;
  for (int i = 0; i < kSamples; ++i) {
    const double x = in.LogUniform(-996, 996);  // about (1.5e-300, 1.3e300)
    m.Add(ScaledError(DetLog(x), std::log(x)), x);
  }
  Report("DetLog (1e-300, 1e300) scaled", m);
  EXPECT_LE(m.err, kTol) << m.Where();
}

TEST(DetMathTest, LogIsRelativelyAccurateNearOne) {
  Inputs in(11);
  MaxError wide, close;
  for (int i = 0; i < kSamples; ++i) {
    const double x = 1.0 + in.In(-0.4, 0.4);
    if (x != 1.0) wide.Add(RelError(DetLog(x), std::log(x)), x);
    const double d = (in.Coin() ? 1 : -1) * in.LogUniform(-50, -3);
    close.Add(RelError(DetLog(1.0 + d), std::log(1.0 + d)), 1.0 + d);
  }
  Report("DetLog 1 +- 0.4 rel", wide);
  Report("DetLog 1 +- [2^-50, 2^-3] rel", close);
  EXPECT_LE(wide.err, kTol) << wide.Where();
  EXPECT_LE(close.err, kTol) << close.Where();
  EXPECT_EQ(DetLog(1.0), 0.0);
}

TEST(DetMathTest, ExpMatchesLibmOnGeneratorRange) {
  Inputs in(12);
  MaxError m, small;
  for (int i = 0; i < kSamples; ++i) {
    const double x = in.In(-700, 700);
    m.Add(RelError(DetExp(x), std::exp(x)), x);
    const double t = in.In(-5, 5);
    small.Add(RelError(DetExp(t), std::exp(t)), t);
  }
  Report("DetExp [-700, 700] rel", m);
  Report("DetExp [-5, 5] rel", small);
  EXPECT_LE(m.err, kTol) << m.Where();
  EXPECT_LE(small.err, kTol) << small.Where();
  EXPECT_EQ(DetExp(0.0), 1.0);
}

TEST(DetMathTest, WrapAngleIsInRangeAndCongruentModTwoPi) {
  const double two_pi = 2 * kDetPi;  // exact: the same constant DetWrapAngle uses
  Inputs in(13);
  for (int i = 0; i < kSamples; ++i) {
    const double a = i % 4 == 0 ? in.In(-10, 10) : in.In(-1e6, 1e6);
    const double w = DetWrapAngle(a);
    ASSERT_TRUE(w >= -kDetPi && w < kDetPi) << "a = " << Show(a) << " -> " << Show(w);
    // a - w must be a whole number of (double) 2 pi up to the rounding of the two operations.
    const long double n = std::round((static_cast<long double>(a) - w) / two_pi);
    const long double residual = static_cast<long double>(a) - w - n * two_pi;
    const double ulp_a = std::nextafter(std::abs(a), INFINITY) - std::abs(a);
    ASSERT_LE(std::abs(residual), 2 * ulp_a + 1e-15) << "a = " << Show(a) << " -> " << Show(w);
  }
  // Angles already in [-pi, pi) away from the upper edge come back unchanged.
  for (double a : {-kDetPi, -3.0, -1.0, -0.0, 0.0, 1e-300, 1.0, 3.0, 3.14159}) {
    EXPECT_EQ(DetWrapAngle(a), a) << Show(a);
  }
  EXPECT_EQ(DetWrapAngle(kDetPi), -kDetPi);
}

// Regression: DetWrapAngle computes a - 2pi * floor((a + pi) / 2pi) and used to correct only the
// upper edge. When the quotient rounds up, the result landed just below -pi: a = nextafter(pi, 0)
// gave -3.1415926535897936, because a + pi is a tie that rounds to 2pi; inputs within a few ulps
// of odd multiples of pi failed the same way (e.g. 0x1.be5938fc3228bp+18).
TEST(DetMathTest, WrapAngleStaysInRangeNextToOddMultiplesOfPi) {
  Inputs in(14);
  int failures = 0;
  for (int i = 0; i < 20000 && failures < 5; ++i) {
    const int64_t n = static_cast<int64_t>(in.In(-159155, 159155));  // |a| up to ~1e6
    double a = static_cast<double>(2 * n + 1) * kDetPi;
    const int steps = static_cast<int>(in.In(-4, 5));
    for (int s = 0; s < std::abs(steps); ++s) {
      a = std::nextafter(a, steps < 0 ? -INFINITY : INFINITY);
    }
    const double w = DetWrapAngle(a);
    if (!(w >= -kDetPi && w < kDetPi)) {
      ++failures;
      ADD_FAILURE() << "a = " << Show(a) << " -> " << Show(w);
    }
  }
  const double a = std::nextafter(kDetPi, 0.0);
  const double w = DetWrapAngle(a);
  EXPECT_TRUE(w >= -kDetPi && w < kDetPi) << "a = " << Show(a) << " -> " << Show(w);
  EXPECT_EQ(w, a) << "a value already in [-pi, pi) should come back unchanged";
}

// Golden values: the generator promises byte-identical files for a seed on every machine, and
// its output is a function of these exact bits. Any change to det_math.cpp's arithmetic
// (constants, term counts, order of operations, contraction into FMA by a compiler flag) shows
// up here first; if the change is intended, regenerate data/sample in the same commit and
// update these patterns. Recorded on x86-64 with GCC 12, -O3 -std=c++20.
TEST(DetMathTest, GoldenBitPatterns) {
  struct Golden {
    const char* what;
    double got;
    uint64_t want;
  };
  const Golden golden[] = {
      {"DetSin(0.5)", DetSin(0.5), 0x3fdeaee8744b05f0ULL},              // 0.47942553860420301
      {"DetCos(2.0)", DetCos(2.0), 0xbfdaa22657537207ULL},              // -0.41614683654714252
      {"DetAtan2(1, -3)", DetAtan2(1.0, -3.0), 0x40068f095fdf593cULL},  // 2.819842099193151
      {"DetLog(10)", DetLog(10.0), 0x40026bb1bbb55516ULL},              // 2.3025850929940459
      {"DetExp(-2.5)", DetExp(-2.5), 0x3fb50385c094f425ULL},            // 0.0820849986238988
  };
  for (const Golden& g : golden) {
    EXPECT_EQ(std::bit_cast<uint64_t>(g.got), g.want)
        << g.what << " = " << Show(g.got) << ", want " << Show(std::bit_cast<double>(g.want));
  }
}

}  // namespace
}  // namespace cdkf::dataset
