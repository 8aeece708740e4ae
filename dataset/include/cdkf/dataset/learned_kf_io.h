// The learned filter's weights file and its training data.
//
// Weights file (little-endian), written by cdkf-train and read by the tracker:
//   bytes 0-7   magic "CDKFLKF1"
//   uint32      number of tensors (12), then per tensor in the order w1 b1 w2 b2 w3 b3 w_ih w_hh
//               b_ih b_hh w_out b_out (learned_kf.h): uint32 rows, uint32 cols (1 for vectors),
//               rows * cols float32 values in row-major order. w_ih has kGainIn columns, or
//               kGainIn + kGainNoiseIn for a gain that also takes the measurement noise.
// The shipped model (models/learned_kf.bin) is also compiled into the binary (BuiltinWeights).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/filter/learned_kf.h"
#include "cdkf/fusion/error_model.h"
#include "cdkf/geometry/box.h"
#include "cdkf/status.h"

namespace cdkf::dataset {

Status WriteLearnedKf(const std::string& path, const filter::LearnedKfWeights& w);
Result<filter::LearnedKfWeights> ReadLearnedKf(const std::string& path);
Result<filter::LearnedKfWeights> ParseLearnedKf(const std::string& bytes,
                                                const std::string& source);
// The model shipped in models/learned_kf.bin.
Result<filter::LearnedKfWeights> BuiltinLearnedKf();
// The noise-aware model shipped in models/learned_kf_noise.bin (its gain also takes each
// measurement's error-model sigma; "weights": "builtin-noise").
Result<filter::LearnedKfWeights> BuiltinLearnedKfNoise();
// The SHA-256 (hex) of the weights a configuration's "weights" names: "builtin" and
// "builtin-noise" the compiled-in bytes (those of models/learned_kf.bin and
// models/learned_kf_noise.bin the build took), a path the file's bytes.
Result<std::string> LearnedKfSha256(const std::string& weights);

// One ground-truth trajectory (consecutive frames of one track id) with the measurements the
// filter sees: a real detection's residual added to the truth where a detection of any agent
// matches the box (best IoU3D >= 0.1), else a residual drawn from those empirical residuals; a
// frame is dropped (no measurement) with probability `miss_rate`. With an error model each
// measurement also carries its sigma: the matched detection's (its agent, range from the ego,
// score and size), or the sigma that came with the drawn residual.
struct TrajectorySample {
  std::string sequence;
  int track_id = 0;
  std::vector<filter::State> truth;
  std::vector<filter::State> measurement;
  std::vector<char> measured;
  std::vector<filter::State> sigma;  // empty without an error model
};

struct TrainingDataStats {
  int64_t boxes = 0;
  int64_t matched = 0;  // boxes whose residual came from a real detection
};

// Reads DIR (V2V4Real layout) for the listed sequences and the agents under detection/.
Result<std::vector<TrajectorySample>> BuildTrajectorySamples(
    const std::string& dir, const std::vector<std::string>& sequences, uint64_t seed,
    double miss_rate, TrainingDataStats* stats, const DetectionErrorModel* model = nullptr);

filter::State BoxToState(const Box3D& b);

}  // namespace cdkf::dataset
