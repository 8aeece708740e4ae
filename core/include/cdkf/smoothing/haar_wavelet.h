// Wavelet-based temporal refinement of a track coordinate (paper Section IV-B): a multi-level
// Haar decomposition of the last W_w positions, soft thresholding of each level's detail
// coefficients with lambda_l = alpha * sigma_l * sqrt(2 log N_l), where sigma_l = median(|q_l|) /
// 0.6745 is the MAD noise estimate of that level and N_l its number of detail coefficients, and
// the inverse transform.
//
// Lengths that are not a multiple of 2^levels are extended at the end by symmetric
// (half-sample) reflection of the signal and the result is cut back to the input length; the
// number of levels is reduced so that every level keeps at least two detail coefficients, and a
// signal shorter than 4 samples is returned unchanged (a young track has nothing to smooth).
// Pure functions; thread-safe.
#pragma once

#include <span>
#include <vector>

namespace cdkf {

struct HaarLevel {
  std::vector<double> detail;  // q_l, length N_l
};

struct HaarDecomposition {
  std::vector<double> approximation;  // a_L of the coarsest level
  std::vector<HaarLevel> levels;      // finest (l = 1) first
};

// Orthonormal Haar analysis (a = (x0 + x1) / sqrt 2, q = (x0 - x1) / sqrt 2) of `levels` levels.
// REQUIRES: signal.size() is a multiple of 2^levels.
HaarDecomposition HaarForward(const std::vector<double>& signal, int levels);
std::vector<double> HaarInverse(const HaarDecomposition& d);

// Soft threshold: sign(q) max(|q| - lambda, 0).
double SoftThreshold(double q, double lambda);

// The denoised signal (same length as `signal`). alpha = 0 reconstructs the input exactly (up
// to rounding). `levels` >= 1 is the requested depth.
std::vector<double> HaarDenoise(const std::vector<double>& signal, int levels, double alpha);

// HaarDenoise(signal, levels, alpha).back(), bit for bit, without reconstructing the other
// samples (a track's refined position is the newest sample of its window).
// REQUIRES: !signal.empty().
double HaarDenoiseLast(const std::vector<double>& signal, int levels, double alpha);
// The same on a view (no copy of the window).
double HaarDenoiseLast(std::span<const double> signal, int levels, double alpha);

}  // namespace cdkf
