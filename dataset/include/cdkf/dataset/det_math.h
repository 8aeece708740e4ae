// Deterministic elementary functions for the scene generator.
//
// The generator promises byte-identical files for the same seed on any machine. libm's sin,
// cos, log, exp and atan2 are not bit-reproducible across implementations (glibc even picks FMA
// or non-FMA code paths at run time), so the generator uses these instead: each is built only
// from IEEE-754 +, -, *, / and sqrt, which every conforming machine rounds identically (the
// project builds with -std=c++20, which keeps floating-point contraction off). Accuracy is about
// 1e-15 relative on the ranges the generator uses, which is all it needs.
#pragma once

namespace cdkf::dataset {

double DetSin(double x);
double DetCos(double x);
// sin and cos of the same angle.
void DetSinCos(double x, double* s, double* c);
// Principal value in (-pi, pi]; DetAtan2(0, 0) == 0.
double DetAtan2(double y, double x);
// Natural logarithm. REQUIRES: x > 0 and finite.
double DetLog(double x);
// e^x for |x| <= 700.
double DetExp(double x);
// Wraps an angle to [-pi, pi).
double DetWrapAngle(double a);

inline constexpr double kDetPi = 3.141592653589793238462643383279502884;

}  // namespace cdkf::dataset
