// A paired bootstrap over sequences: how far a difference between two runs on the same sequences
// is from noise (cdkf compare).
//
// One resample draws as many sequences as there are, with replacement; it is a list of
// multiplicities (multiplicity[i] copies of sequence i). Both runs are combined over the same
// resample and the statistic is the difference b - a of their combined values. The interval is
// the percentile interval of those differences (linear interpolation between order statistics,
// numpy's default), optionally translated so that the full sample's combined difference lands
// on the difference the caller reports (see PairedBootstrap).
//
// The resamples come from dataset::Rng (rng.h), so the same options give the same resamples on
// any machine; drawing them once and passing the same list for every metric and every pair of
// runs resamples all of them alike.
//
// How a run's metric combines over sequences (SequenceValues, Combine) is the caller's: a sum of
// the sequences' counts, or a weighted mean of the sequences' values. The evaluation document's
// summary metrics combine as RecombinationOf says; that is an approximation of the evaluator's own
// combination (tracking_eval.h, trackeval.h), which needs per-threshold and per-alpha counts the
// document does not keep.
//
// Pure computation; no I/O. Thread-compatible.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/dataset/eval_json.h"
#include "cdkf/status.h"

namespace cdkf::dataset {

struct BootstrapOptions {
  int resamples = 1000;      // [count] resamples of the sequences, 1 ... kMaxResamples
  uint64_t seed = 1;         // the resamples' seed (Rng)
  double confidence = 0.95;  // [1] coverage of the interval, in (0, 1)
};
inline constexpr int kMaxResamples = 1000000;

// InvalidArgument naming --bootstrap or --confidence when one is out of range.
Status CheckBootstrapOptions(const BootstrapOptions& options);

// The resamples of `num_sequences` sequences: options.resamples lists of num_sequences
// multiplicities that each sum to num_sequences. Empty when num_sequences is 0.
// REQUIRES: CheckBootstrapOptions(options).ok().
std::vector<std::vector<int>> DrawResamples(size_t num_sequences, const BootstrapOptions& options);

enum class Combine {
  kSum,           // the sum of the sequences' values (counts)
  kWeightedMean,  // the mean of the sequences' values weighted by their weights
};

// One run's metric, sequence by sequence, in the order both runs of a pair share. A value that
// is not finite (n/a) makes every resample that draws its sequence n/a, unless its weight in a
// weighted mean is 0.
struct SequenceValues {
  std::vector<double> values;
  std::vector<double> weights;  // kWeightedMean: each sequence's weight (>= 0); kSum ignores it
};

// The combined value of one resample; NaN when a drawn sequence's value (or weight) is not
// finite, or a weighted mean's drawn weights sum to 0.
// REQUIRES: multiplicity.size() == values.size() (== weights.size() for kWeightedMean).
double Combined(const SequenceValues& run, Combine combine, const std::vector<int>& multiplicity);

struct DeltaInterval {
  double low = 0, high = 0;  // the interval of b - a
  double sample_delta = 0;   // b - a combined over the sequences as given (every multiplicity 1)
  int resamples = 0;         // [count] resamples whose difference was finite (the interval's)
};

// The paired bootstrap interval of b - a over `resamples` at `confidence`. With
// `reported_delta` the interval is translated by reported_delta - sample_delta: the spread of the
// resamples around the difference the caller reports (the evaluator's own overall difference),
// for a combination that only approximates the evaluator's.
// InvalidArgument when a and b have different numbers of sequences (or of weights for
// kWeightedMean), there is no sequence or no resample, or no resample's difference is finite.
Result<DeltaInterval> PairedBootstrap(const SequenceValues& a, const SequenceValues& b,
                                      Combine combine,
                                      const std::vector<std::vector<int>>& resamples,
                                      double confidence,
                                      std::optional<double> reported_delta = std::nullopt);

// How a summary metric of the evaluation document (kSummaryMetrics) combines over sequences:
//  * counts (ids frag tp fp fn): summed;
//  * precision: weighted by the sequence's tracker boxes counted (tp + fp), motp by its matches
//    (tp): with those weights the mean is the ratio of the summed counts;
//  * every other percentage (samota amota amotp mota mt ml recall hota deta assa loca idf1):
//    weighted by the sequence's ground-truth boxes (tp + fn); for mota and recall that is again
//    the ratio of the summed counts.
// Approximate in every case: each sequence's counts are at its own best score threshold (the
// overall's are at one threshold for all), sAMOTA / AMOTA / AMOTP average recall sweeps taken
// at each sequence's thresholds, and TrackEval's HOTA, DetA, AssA, LocA and IDF1 are stored as
// means over the alphas without their per-alpha counts.
enum class Weight { kNone, kGroundTruth, kMatches, kTrackerBoxes };
struct Recombination {
  Combine combine;
  Weight weight;
};
Recombination RecombinationOf(const MetricInfo& metric);

// One run's `metric` in `protocol` for each of `sequences`, from its evaluation document's
// "per_sequence" ({sequence: {protocol: summary}}), with the weights RecombinationOf names. A
// sequence, protocol block or value the document lacks (or has null) gives NaN.
SequenceValues SequenceValuesOf(const nlohmann::json& per_sequence,
                                const std::vector<std::string>& sequences,
                                const std::string& protocol, const MetricInfo& metric);

}  // namespace cdkf::dataset
