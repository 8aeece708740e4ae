// TrackConfidence: the probability that an output track is a true object at this frame, learned
// from what the tracker knows about the track then (hits, misses, age, how many agents' boxes its
// last measurement fused, that measurement's score and expected centre error, its range).
//
// The model is a logistic regression on a few standardized inputs:
//   u = ConfidenceInputs(features)                  fixed transforms (counts as log(1 + n))
//   z_k = (u_k - mean_k) / scale_k                  standardized with the training set's moments
//   p = sigmoid(bias + sum_k weight_k z_k)
// fitted by FitTrackConfidence: L2-regularized maximum likelihood (the bias is not penalized),
// Newton / IRLS steps solved with LDLT, step halving until the objective does not increase. The
// fit is deterministic: the same samples in the same order give the same model bit for bit.
//
// With a model in TrackConfidenceParams (CdkfParams::confidence), each output track's
// info.score becomes the model's probability and the tracks below min_probability are not
// output in that frame (they stay tracked). Without a model nothing changes.
//
// Pure computation, no I/O (the model's file is dataset/track_confidence_io.h's). The model is
// immutable after the fit and may be shared by threads.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <unordered_set>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::tracker {

// What the tracker knows about one output track at one frame.
struct TrackConfidenceFeatures {
  double hits = 1;               // [frames] frames with a matched detection since birth (>= 1)
  double time_since_update = 0;  // [frames] consecutive frames without a detection, 0 = this one
  double age = 0;                // [frames] frames since the track's birth (0 at birth)
  double agents = 1;             // agents whose boxes the last measurement fused (>= 1)
  double score = 0;              // the last measurement's score (after the cluster's boost)
  double centre_sigma = 0;       // [m] its expected centre error sqrt(sx^2 + sy^2 + sz^2) from
                                 // the error model; 0 when the pipeline has none
  double range = 0;              // [m] ground-plane distance hypot(x, z) of the box from the ego
};

// The model's inputs, in the order of kConfidenceInputNames (the model file names them).
enum ConfidenceInput {
  kLogHits = 0,      // log(1 + hits)
  kTimeSinceUpdate,  // time_since_update
  kLogAge,           // log(1 + age)
  kAgents,           // agents
  kScore,            // score
  kCentreSigma,      // centre_sigma
  kRange,            // range
  kConfidenceDim
};
inline constexpr std::array<const char*, kConfidenceDim> kConfidenceInputNames = {
    "log_hits", "time_since_update", "log_age", "agents", "score", "centre_sigma", "range"};
using ConfidenceVec = Eigen::Matrix<double, kConfidenceDim, 1>;

// The fixed transforms of the features into the model's inputs (before standardization).
ConfidenceVec ConfidenceInputs(const TrackConfidenceFeatures& f);

struct TrackConfidenceModel {
  ConfidenceVec mean = ConfidenceVec::Zero();    // of each input over the training samples
  ConfidenceVec scale = ConfidenceVec::Ones();   // its standard deviation (1 for a constant one)
  ConfidenceVec weight = ConfidenceVec::Zero();  // per standardized input
  double bias = 0;

  // Every number finite, every scale > 0.
  bool Valid() const;
  // bias + weight . z: the log-odds that the track is a true object.
  double Logit(const TrackConfidenceFeatures& f) const;
  // sigmoid(Logit) in [0, 1]; 0 for features whose logit is not a number.
  double Probability(const TrackConfidenceFeatures& f) const;
};

// One output track at one frame and whether it matched a ground-truth box there.
struct ConfidenceSample {
  TrackConfidenceFeatures features;
  bool label = false;
};

struct ConfidenceFitOptions {
  double l2 = 1e-4;          // penalty (l2 / 2) |weight|^2 on the mean log-loss; > 0
  int max_iterations = 100;  // Newton steps
  double tolerance = 1e-10;  // stop when the largest step entry is below this
};

// The maximum of  -mean log-likelihood - (l2 / 2) |weight|^2  over the samples.
// InvalidArgument when there are no samples, only one label, a feature that is not finite
// (naming the sample), or options out of range; Internal when Newton does not converge.
Result<TrackConfidenceModel> FitTrackConfidence(const std::vector<ConfidenceSample>& samples,
                                                const ConfidenceFitOptions& options = {});

// How well predicted probabilities match the labels.
struct ReliabilityBin {
  int64_t count = 0;
  double mean_predicted = 0;  // mean probability of the bin's samples (0 when empty)
  double observed_rate = 0;   // share of true samples in the bin (0 when empty)
};
inline constexpr int kReliabilityBins = 10;  // [0, 0.1), [0.1, 0.2), ..., [0.9, 1]
struct ConfidenceCalibration {
  int64_t samples = 0;
  double base_rate = 0;  // the constant predictor's probability (the training share of trues)
  std::array<ReliabilityBin, kReliabilityBins> bins;
  double log_loss = 0;           // mean -log p(label), probabilities clamped to [1e-12, 1 - 1e-12]
  double brier = 0;              // mean (p - label)^2
  double log_loss_constant = 0;  // the same for the constant base_rate
  double brier_constant = 0;
};
ConfidenceCalibration CalibrateTrackConfidence(const TrackConfidenceModel& model,
                                               const std::vector<ConfidenceSample>& samples,
                                               double base_rate);
// The calibration of all the parts' samples together, each part scored by its own model and
// constant (the held-out folds of a cross-validation): counts add, every mean is weighted by
// its samples. Exact: the same as calibrating the pooled predictions directly.
ConfidenceCalibration PoolCalibrations(const std::vector<ConfidenceCalibration>& parts);

// The output policy of a pipeline (CdkfParams::confidence).
struct TrackConfidenceParams {
  std::shared_ptr<const TrackConfidenceModel> model;  // null: scores and outputs unchanged
  std::string source;                                 // "builtin" or a path, for reports
  double min_probability = 0;  // a track below this is not output in that frame (kept tracked)
  // Hold a track back only until it first reaches min_probability: from then on it is output
  // in every frame it is tracked, whatever its probability (its score still is that).
  bool hold_until_confirmed = false;
};

// The features of one output track (its bookkeeping and last measurement).
TrackConfidenceFeatures FeaturesOf(const TrackOutput& track);

// With a model: sets each track's info.score to its probability and removes the tracks below
// params.min_probability, keeping the order of the others. Without one: nothing.
// With hold_until_confirmed, `confirmed` (the pipeline's, across frames; required then) holds
// the ids that reached min_probability in an earlier frame: they are kept whatever their
// probability; ids no longer among `tracks` (aged out) leave it.
void ApplyTrackConfidence(const TrackConfidenceParams& params, std::vector<TrackOutput>* tracks,
                          std::unordered_set<int>* confirmed = nullptr);

// Which tracks of one frame match a ground-truth box of that frame: Hungarian assignment on 3D
// IoU (the evaluator's matching), a pair kept at IoU >= min_iou. The caller passes the truth of
// the tracks' class only. Returns one flag per track.
std::vector<bool> MatchTracksToTruth(const std::vector<TrackOutput>& tracks,
                                     const std::vector<Box3D>& truth, double min_iou);

}  // namespace cdkf::tracker
