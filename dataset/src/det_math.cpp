#include "cdkf/dataset/det_math.h"

#include <cmath>

namespace cdkf::dataset {

namespace {

// pi/2 split for Cody-Waite reduction (fdlibm's pio2_1, pio2_2, pio2_2t).
constexpr double kPio2Hi = 1.57079632673412561417e+00;
constexpr double kPio2Mid = 6.07710050630396597660e-11;
constexpr double kPio2Lo = 2.02226624879595063154e-21;
constexpr double kTwoOverPi = 6.36619772367581382433e-01;

// Taylor series on |r| <= pi/4 (terms to r^19 / r^20: error < 1e-17).
double SinPoly(double r) {
  const double r2 = r * r;
  double term = r, sum = r;
  for (int k = 1; k <= 9; ++k) {
    term *= -r2 / static_cast<double>((2 * k) * (2 * k + 1));
    sum += term;
  }
  return sum;
}
double CosPoly(double r) {
  const double r2 = r * r;
  double term = 1.0, sum = 1.0;
  for (int k = 1; k <= 10; ++k) {
    term *= -r2 / static_cast<double>((2 * k - 1) * (2 * k));
    sum += term;
  }
  return sum;
}

// x = k * pi/2 + r with |r| <= ~pi/4; returns r and k mod 4.
double Reduce(double x, int* quadrant) {
  const double k = std::nearbyint(x * kTwoOverPi);
  const double r = ((x - k * kPio2Hi) - k * kPio2Mid) - k * kPio2Lo;
  long long q = static_cast<long long>(k) % 4;
  if (q < 0) q += 4;
  *quadrant = static_cast<int>(q);
  return r;
}

// atan on |t| <= 1: two half-angle reductions atan(t) = 2 atan(t / (1 + sqrt(1 + t^2))) bring
// |t| below 0.2, then the Taylor series.
double AtanUnit(double t) {
  for (int i = 0; i < 2; ++i) t = t / (1.0 + std::sqrt(1.0 + t * t));
  const double t2 = t * t;
  double term = t, sum = t;
  for (int k = 1; k <= 12; ++k) {
    term *= -t2;
    sum += term / static_cast<double>(2 * k + 1);
  }
  return 4.0 * sum;
}

}  // namespace

void DetSinCos(double x, double* s, double* c) {
  int q = 0;
  const double r = Reduce(x, &q);
  const double sr = SinPoly(r), cr = CosPoly(r);
  switch (q) {
    case 0:
      *s = sr;
      *c = cr;
      break;
    case 1:
      *s = cr;
      *c = -sr;
      break;
    case 2:
      *s = -sr;
      *c = -cr;
      break;
    default:
      *s = -cr;
      *c = sr;
      break;
  }
}

double DetSin(double x) {
  double s, c;
  DetSinCos(x, &s, &c);
  return s;
}

double DetCos(double x) {
  double s, c;
  DetSinCos(x, &s, &c);
  return c;
}

double DetAtan2(double y, double x) {
  if (x == 0.0 && y == 0.0) return 0.0;
  const double ax = std::abs(x), ay = std::abs(y);
  double a = ay <= ax ? AtanUnit(ay / ax) : kDetPi / 2 - AtanUnit(ax / ay);
  if (x < 0) a = kDetPi - a;
  return y < 0 ? -a : a;
}

double DetLog(double x) {
  int e = 0;
  double m = std::frexp(x, &e);  // exact: x = m 2^e, m in [0.5, 1)
  if (m < 0.70710678118654752440) {
    m *= 2.0;
    e -= 1;
  }
  const double s = (m - 1.0) / (m + 1.0);  // |s| <= 0.1716
  const double s2 = s * s;
  double term = s, sum = s;
  for (int k = 1; k <= 14; ++k) {
    term *= s2;
    sum += term / static_cast<double>(2 * k + 1);
  }
  constexpr double kLn2Hi = 6.93147180369123816490e-01, kLn2Lo = 1.90821492927058770002e-10;
  const double de = static_cast<double>(e);
  return de * kLn2Hi + (2.0 * sum + de * kLn2Lo);
}

double DetExp(double x) {
  constexpr double kLn2Hi = 6.93147180369123816490e-01, kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kInvLn2 = 1.44269504088896338700e+00;
  const double k = std::nearbyint(x * kInvLn2);
  const double r = (x - k * kLn2Hi) - k * kLn2Lo;  // |r| <= ~0.35
  double term = 1.0, sum = 1.0;
  for (int i = 1; i <= 18; ++i) {
    term *= r / static_cast<double>(i);
    sum += term;
  }
  return std::ldexp(sum, static_cast<int>(k));  // exact scaling
}

double DetWrapAngle(double a) {
  const double two_pi = 2 * kDetPi;
  a = a - two_pi * std::floor((a + kDetPi) / two_pi);
  // Rounding in (a + pi) / 2 pi can land one period off at the edges.
  if (a >= kDetPi) a -= two_pi;
  if (a < -kDetPi) a += two_pi;
  return a;
}

}  // namespace cdkf::dataset
