#include "cdkf/smoothing/haar_wavelet.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <utility>

#include "cdkf/check.h"

namespace cdkf {

namespace {

constexpr double kInvSqrt2 = 1.0 / std::numbers::sqrt2;
// median(|q|) of N(0, sigma^2) samples is sigma * Phi^-1(3/4) = 0.6745 sigma (Donoho-Johnstone).
constexpr double kMadToSigma = 0.6745;
// Shorter signals are returned unchanged (header contract).
constexpr std::size_t kMinLength = 4;
// Every level keeps at least this many detail coefficients: with one, sqrt(2 log 1) = 0 and the
// MAD estimate is the coefficient itself, so the level could not be thresholded meaningfully.
constexpr std::size_t kMinDetails = 2;
// More levels than this would overflow the 2^levels block size; no window is that long.
constexpr int kMaxLevels = 30;

// median(|v|); the mean of the two middle values for an even count. REQUIRES: !v.empty().
double MedianAbs(std::vector<double> v) {
  for (double& x : v) x = std::abs(x);
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  // After nth_element every value before `mid` is <= upper; the largest of them is the lower
  // middle value.
  const double lower = *std::max_element(v.begin(), v.begin() + mid);
  return 0.5 * (lower + upper);
}

// The deepest decomposition, at most `requested` levels, whose coarsest level of the extended
// signal (length ceil(n / 2^L) 2^L) still has kMinDetails coefficients: ceil(n / 2^L) >= 2.
int EffectiveLevels(std::size_t n, int requested) {
  int levels = std::min(requested, kMaxLevels);
  while (levels > 0) {
    const std::size_t block = std::size_t{1} << levels;
    if ((n + block - 1) / block >= kMinDetails) break;
    --levels;
  }
  return levels;
}

// Extends `x` at the end to length m by half-sample symmetric reflection: x[n-1], x[n-2], ...
// (and, should the reflection run past x[0], back again, so that any m is served).
std::vector<double> ExtendSymmetric(const std::vector<double>& x, std::size_t m) {
  const std::size_t n = x.size();
  std::vector<double> out(x);
  out.reserve(m);
  for (std::size_t i = n; i < m; ++i) {
    const std::size_t k = i % (2 * n);
    out.push_back(k < n ? x[k] : x[2 * n - 1 - k]);
  }
  return out;
}

// Every track's window, every frame: HaarDenoise for an extended length m <= kSmall on the stack,
// the same arithmetic in the same order as the general path (HaarForward, MedianAbs,
// SoftThreshold, HaarInverse), so the result is bit for bit the same.
constexpr std::size_t kSmall = 64;

double SoftThresholdValue(double q, double lambda);

inline double MedianAbsSmall(const double* q, std::size_t size) {
  // The two middle values of 2 or 4 without branches (a sorting network's comparators; min and
  // max are exact, so the middle values, and their sum, are those of a sort).
  if (size == 2) return 0.5 * (std::abs(q[0]) + std::abs(q[1]));
  if (size == 4) {
    const double a = std::abs(q[0]), b = std::abs(q[1]), c = std::abs(q[2]), d = std::abs(q[3]);
    const double lo = std::max(std::min(a, b), std::min(c, d));
    const double hi = std::min(std::max(a, b), std::max(c, d));
    return 0.5 * (lo + hi);
  }
  // Insertion sort: a level holds at most kSmall / 2 values, usually 2 to 8.
  double v[kSmall];
  for (std::size_t i = 0; i < size; ++i) {
    const double x = std::abs(q[i]);
    std::size_t j = i;
    for (; j > 0 && v[j - 1] > x; --j) v[j] = v[j - 1];
    v[j] = x;
  }
  const std::size_t mid = size / 2;
  if (size % 2 == 1) return v[mid];
  return 0.5 * (v[mid - 1] + v[mid]);
}

// sqrt(2 log N) for N <= kSmall / 2, computed once with the same calls as the general path.
double SqrtTwoLog(std::size_t size) {
  static const auto table = [] {
    std::array<double, kSmall / 2 + 1> t{};
    for (std::size_t i = 1; i < t.size(); ++i)
      t[i] = std::sqrt(2.0 * std::log(static_cast<double>(i)));
    return t;
  }();
  return table[size];
}

// x[0, n) extended to m samples by half-sample symmetric reflection (pywt's "symmetric" mode).
inline void Extend(const double* x, std::size_t n, std::size_t m, double* a) {
  for (std::size_t i = 0; i < m; ++i) {
    if (i < n) {
      a[i] = x[i];
    } else {
      const std::size_t k = i % (2 * n);
      a[i] = k < n ? x[k] : x[2 * n - 1 - k];
    }
  }
}

// One level of the forward Haar transform of a[0, len), in place: the approximation to
// a[0, len / 2), the details to detail[0, len / 2).
inline void ForwardLevel(double* a, std::size_t len, double* detail) {
  const std::size_t half = len / 2;
  // In place: a[i] is written after a[2 i] and a[2 i + 1], the last samples that read it.
  for (std::size_t i = 0; i < half; ++i) {
    const double even = a[2 * i], odd = a[2 * i + 1];
    a[i] = (even + odd) * kInvSqrt2;
    detail[i] = (even - odd) * kInvSqrt2;
  }
}

// The forward transform and thresholding of SmallDenoise, kept for the inverse.
struct SmallCoefficients {
  double approximation[kSmall];  // the coarsest approximation (m >> depth values)
  double detail[kMaxLevels][kSmall / 2];
  std::size_t detail_size[kMaxLevels];
  int depth = 0;
};

void SmallForward(const double* x, std::size_t n, std::size_t m, int depth, double alpha,
                  SmallCoefficients* c) {
  double* a = c->approximation;
  c->depth = depth;
  Extend(x, n, m, a);
  std::size_t len = m;
  for (int l = 0; l < depth; ++l) {
    ForwardLevel(a, len, c->detail[l]);
    c->detail_size[l] = len / 2;
    len /= 2;
  }
  if (alpha > 0.0) {
    for (int l = 0; l < depth; ++l) {
      const double sigma = MedianAbsSmall(c->detail[l], c->detail_size[l]) / kMadToSigma;
      const double lambda = alpha * sigma * SqrtTwoLog(c->detail_size[l]);
      for (std::size_t i = 0; i < c->detail_size[l]; ++i)
        c->detail[l][i] = SoftThresholdValue(c->detail[l][i], lambda);
    }
  }
}

std::vector<double> SmallDenoise(const std::vector<double>& x, std::size_t m, int depth,
                                 double alpha) {
  SmallCoefficients c;
  SmallForward(x.data(), x.size(), m, depth, alpha, &c);
  double* a = c.approximation;
  double next[kSmall];
  for (int l = depth - 1; l >= 0; --l) {
    const std::size_t size = c.detail_size[l];
    for (std::size_t i = 0; i < size; ++i) {
      next[2 * i] = (a[i] + c.detail[l][i]) * kInvSqrt2;
      next[2 * i + 1] = (a[i] - c.detail[l][i]) * kInvSqrt2;
    }
    std::copy(next, next + 2 * size, a);
  }
  return std::vector<double>(a, a + x.size());
}

// Sample t of SmallDenoise: only the coefficients on t's path are combined (and thresholded),
// with the same operations as the full transform. kM / kDepth > 0 fix m and depth at compile
// time (the windows of the presets), so that the loops unroll; 0 takes them from m and depth.
template <std::size_t kM, int kDepth>
double SmallDenoiseAt(const double* x, std::size_t n, std::size_t m_arg, int depth_arg,
                      double alpha, std::size_t t) {
  const std::size_t m = kM > 0 ? kM : m_arg;
  const int depth = kDepth > 0 ? kDepth : depth_arg;
  double a[kM > 0 ? kM : kSmall];
  double detail[kDepth > 0 ? kDepth : kMaxLevels][kM > 0 ? kM / 2 : kSmall / 2];
  Extend(x, n, m, a);
  std::size_t len = m;
  for (int l = 0; l < depth; ++l) {
    ForwardLevel(a, len, detail[l]);
    len /= 2;
  }
  double value = a[t >> depth];
  for (int l = depth - 1; l >= 0; --l) {
    const std::size_t i = t >> (l + 1);
    double q = detail[l][i];
    if (alpha > 0.0) {
      const std::size_t size = m >> (l + 1);
      const double sigma = MedianAbsSmall(detail[l], size) / kMadToSigma;
      const double lambda = alpha * sigma * SqrtTwoLog(size);
      q = SoftThresholdValue(q, lambda);
    }
    value = ((t >> l) & 1) == 0 ? (value + q) * kInvSqrt2 : (value - q) * kInvSqrt2;
  }
  return value;
}

}  // namespace

HaarDecomposition HaarForward(const std::vector<double>& signal, int levels) {
  CDKF_CHECK(levels >= 0 && levels <= kMaxLevels);
  CDKF_CHECK(signal.size() % (std::size_t{1} << levels) == 0);
  HaarDecomposition d;
  d.levels.reserve(levels);
  std::vector<double> a = signal;
  for (int l = 0; l < levels; ++l) {
    const std::size_t half = a.size() / 2;
    std::vector<double> next(half);
    HaarLevel level;
    level.detail.resize(half);
    for (std::size_t i = 0; i < half; ++i) {
      next[i] = (a[2 * i] + a[2 * i + 1]) * kInvSqrt2;
      level.detail[i] = (a[2 * i] - a[2 * i + 1]) * kInvSqrt2;
    }
    d.levels.push_back(std::move(level));
    a = std::move(next);
  }
  d.approximation = std::move(a);
  return d;
}

std::vector<double> HaarInverse(const HaarDecomposition& d) {
  std::vector<double> a = d.approximation;
  for (auto it = d.levels.rbegin(); it != d.levels.rend(); ++it) {
    const std::vector<double>& q = it->detail;
    CDKF_CHECK(q.size() == a.size());
    std::vector<double> finer(2 * a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      finer[2 * i] = (a[i] + q[i]) * kInvSqrt2;
      finer[2 * i + 1] = (a[i] - q[i]) * kInvSqrt2;
    }
    a = std::move(finer);
  }
  return a;
}

double SoftThreshold(double q, double lambda) { return SoftThresholdValue(q, lambda); }

namespace {
double SoftThresholdValue(double q, double lambda) {
  const double magnitude = std::max(std::abs(q) - lambda, 0.0);
  if (q > 0) return magnitude;
  if (q < 0) return -magnitude;
  return q;  // 0 stays 0 (sign(0) = 0); NaN stays NaN
}
}  // namespace

std::vector<double> HaarDenoise(const std::vector<double>& signal, int levels, double alpha) {
  CDKF_CHECK(std::isfinite(alpha) && alpha >= 0.0);
  const std::size_t n = signal.size();
  if (n < kMinLength) return signal;
  // A non-finite sample would poison the whole window (and the median's ordering); there is
  // nothing sensible to smooth, so the window is passed through.
  for (double x : signal) {
    if (!std::isfinite(x)) return signal;
  }
  const int depth = EffectiveLevels(n, levels);
  if (depth == 0) return signal;

  const std::size_t block = std::size_t{1} << depth;
  const std::size_t m = (n + block - 1) / block * block;
  if (m <= kSmall) return SmallDenoise(signal, m, depth, alpha);
  HaarDecomposition d = HaarForward(ExtendSymmetric(signal, m), depth);
  if (alpha > 0.0) {
    for (HaarLevel& level : d.levels) {
      std::vector<double>& q = level.detail;
      const double sigma = MedianAbs(q) / kMadToSigma;
      // lambda_l = alpha sigma_l sqrt(2 log N_l) (paper Section IV-B).
      const double lambda =
          alpha * sigma * std::sqrt(2.0 * std::log(static_cast<double>(q.size())));
      for (double& c : q) c = SoftThreshold(c, lambda);
    }
  }
  std::vector<double> out = HaarInverse(d);
  out.resize(n);
  return out;
}

double HaarDenoiseLast(const std::vector<double>& signal, int levels, double alpha) {
  return HaarDenoiseLast(std::span<const double>(signal), levels, alpha);
}

double HaarDenoiseLast(std::span<const double> signal, int levels, double alpha) {
  CDKF_CHECK(!signal.empty());
  CDKF_CHECK(std::isfinite(alpha) && alpha >= 0.0);
  const std::size_t n = signal.size();
  if (n < kMinLength) return signal.back();
  for (double x : signal) {
    if (!std::isfinite(x)) return signal.back();
  }
  const int depth = EffectiveLevels(n, levels);
  if (depth == 0) return signal.back();
  const std::size_t block = std::size_t{1} << depth;
  const std::size_t m = (n + block - 1) / block * block;
  if (m > kSmall) {
    return HaarDenoise(std::vector<double>(signal.begin(), signal.end()), levels, alpha).back();
  }
  // Windows of 5 to 8 and of 4 samples (the cdkf preset's window of 8), and of 9 to 16.
  if (m == 8 && depth == 2) return SmallDenoiseAt<8, 2>(signal.data(), n, m, depth, alpha, n - 1);
  if (m == 4 && depth == 1) return SmallDenoiseAt<4, 1>(signal.data(), n, m, depth, alpha, n - 1);
  if (m == 16 && depth == 3) return SmallDenoiseAt<16, 3>(signal.data(), n, m, depth, alpha, n - 1);
  return SmallDenoiseAt<0, 0>(signal.data(), n, m, depth, alpha, n - 1);
}

}  // namespace cdkf
