// Rng: a seeded, portable pseudo-random generator with its own distributions.
//
// The standard library's engines are portable but its distributions are not (libstdc++ and libc++
// draw normals differently), so the scene generator uses this: xoshiro256** seeded through
// SplitMix64, with distributions built on det_math.h. The same seed gives the same stream on any
// machine. Not thread-safe; cheap to copy (a copy continues the same stream independently).
#pragma once

#include <cstdint>

namespace cdkf::dataset {

class Rng {
 public:
  explicit Rng(uint64_t seed);

  // A generator for sub-stream `stream` of `seed` (e.g. one per sequence or per agent), so that
  // adding draws to one part of the generator does not shift the others.
  static Rng Stream(uint64_t seed, uint64_t stream);

  uint64_t NextU64();
  double Uniform();                      // [0, 1), 53 bits
  double Uniform(double lo, double hi);  // [lo, hi)
  // Uniform integer in [0, n). REQUIRES: n > 0.
  uint64_t UniformInt(uint64_t n);
  int UniformInt(int lo, int hi);  // [lo, hi] inclusive
  bool Bernoulli(double p);
  double Normal();  // standard normal (Marsaglia's polar method)
  double Normal(double mean, double stddev);
  // Poisson by inversion. REQUIRES: 0 <= lambda <= 100.
  int Poisson(double lambda);

 private:
  uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0;
};

}  // namespace cdkf::dataset
