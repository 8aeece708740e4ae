#include "cdkf/dataset/paired_bootstrap.h"

#include <algorithm>
#include <cmath>

#include "cdkf/dataset/rng.h"

namespace cdkf::dataset {

namespace {

// numpy.quantile's default ("linear"): between the order statistics at (n - 1) * p.
double Quantile(const std::vector<double>& sorted, double p) {
  const double h = static_cast<double>(sorted.size() - 1) * p;
  const size_t lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

double Number(const nlohmann::json& block, const char* key) {
  if (!block.is_object()) return NAN;
  const auto it = block.find(key);
  return it != block.end() && it->is_number() ? it->get<double>() : NAN;
}

}  // namespace

Status CheckBootstrapOptions(const BootstrapOptions& options) {
  if (options.resamples < 1 || options.resamples > kMaxResamples) {
    return Status::InvalidArgument("--bootstrap " + std::to_string(options.resamples) +
                                   ": expected 1 ... " + std::to_string(kMaxResamples) +
                                   " resamples");
  }
  if (!(options.confidence > 0 && options.confidence < 1)) {
    return Status::InvalidArgument("--confidence " + std::to_string(options.confidence) +
                                   ": expected a value in (0, 1), e.g. 0.95");
  }
  return Status::Ok();
}

std::vector<std::vector<int>> DrawResamples(size_t num_sequences, const BootstrapOptions& options) {
  std::vector<std::vector<int>> resamples;
  if (num_sequences == 0) return resamples;
  Rng rng(options.seed);
  resamples.reserve(static_cast<size_t>(options.resamples));
  for (int r = 0; r < options.resamples; ++r) {
    std::vector<int> multiplicity(num_sequences, 0);
    for (size_t k = 0; k < num_sequences; ++k) ++multiplicity[rng.UniformInt(num_sequences)];
    resamples.push_back(std::move(multiplicity));
  }
  return resamples;
}

double Combined(const SequenceValues& run, Combine combine, const std::vector<int>& multiplicity) {
  double sum = 0, weight = 0;
  for (size_t i = 0; i < multiplicity.size(); ++i) {
    if (multiplicity[i] == 0) continue;
    const double m = multiplicity[i];
    if (combine == Combine::kSum) {
      if (!std::isfinite(run.values[i])) return NAN;
      sum += m * run.values[i];
      continue;
    }
    // A sequence of weight 0 (no match, say) adds nothing, even where its value is n/a.
    if (run.weights[i] == 0) continue;
    if (!std::isfinite(run.weights[i]) || !std::isfinite(run.values[i])) return NAN;
    sum += m * run.weights[i] * run.values[i];
    weight += m * run.weights[i];
  }
  if (combine == Combine::kSum) return sum;
  return weight > 0 ? sum / weight : NAN;
}

Result<DeltaInterval> PairedBootstrap(const SequenceValues& a, const SequenceValues& b,
                                      Combine combine,
                                      const std::vector<std::vector<int>>& resamples,
                                      double confidence, std::optional<double> reported_delta) {
  const size_t n = a.values.size();
  if (b.values.size() != n) {
    return Status::InvalidArgument("paired bootstrap: the runs have " + std::to_string(n) +
                                   " and " + std::to_string(b.values.size()) +
                                   " sequences; a pair needs the same sequences");
  }
  if (combine == Combine::kWeightedMean && (a.weights.size() != n || b.weights.size() != n)) {
    return Status::InvalidArgument("paired bootstrap: " + std::to_string(n) + " sequences but " +
                                   std::to_string(a.weights.size()) + " and " +
                                   std::to_string(b.weights.size()) + " weights");
  }
  if (n == 0) return Status::InvalidArgument("paired bootstrap: no sequence to resample");
  if (resamples.empty()) return Status::InvalidArgument("paired bootstrap: no resample");
  std::vector<double> deltas;
  deltas.reserve(resamples.size());
  for (const std::vector<int>& m : resamples) {
    if (m.size() != n) {
      return Status::InvalidArgument("paired bootstrap: a resample of " + std::to_string(m.size()) +
                                     " sequences, not " + std::to_string(n));
    }
    const double d = Combined(b, combine, m) - Combined(a, combine, m);
    if (std::isfinite(d)) deltas.push_back(d);
  }
  if (deltas.empty()) {
    return Status::InvalidArgument(
        "paired bootstrap: no resample has a finite difference (a value is n/a)");
  }
  std::sort(deltas.begin(), deltas.end());
  DeltaInterval out;
  out.resamples = static_cast<int>(deltas.size());
  out.sample_delta =
      Combined(b, combine, std::vector<int>(n, 1)) - Combined(a, combine, std::vector<int>(n, 1));
  out.low = Quantile(deltas, (1 - confidence) / 2);
  out.high = Quantile(deltas, (1 + confidence) / 2);
  if (reported_delta && std::isfinite(out.sample_delta)) {
    const double shift = *reported_delta - out.sample_delta;
    out.low += shift;
    out.high += shift;
  }
  return out;
}

Recombination RecombinationOf(const MetricInfo& metric) {
  if (!metric.percent) return {Combine::kSum, Weight::kNone};
  const std::string key = metric.key;
  if (key == "precision") return {Combine::kWeightedMean, Weight::kTrackerBoxes};
  if (key == "motp") return {Combine::kWeightedMean, Weight::kMatches};
  return {Combine::kWeightedMean, Weight::kGroundTruth};
}

SequenceValues SequenceValuesOf(const nlohmann::json& per_sequence,
                                const std::vector<std::string>& sequences,
                                const std::string& protocol, const MetricInfo& metric) {
  const Recombination r = RecombinationOf(metric);
  SequenceValues out;
  for (const std::string& name : sequences) {
    const nlohmann::json* block = nullptr;
    if (per_sequence.is_object() && per_sequence.contains(name) && per_sequence[name].is_object() &&
        per_sequence[name].contains(protocol)) {
      block = &per_sequence[name][protocol];
    }
    const nlohmann::json none;
    const nlohmann::json& b = block != nullptr ? *block : none;
    out.values.push_back(Number(b, metric.key));
    const double tp = Number(b, "tp"), fp = Number(b, "fp"), fn = Number(b, "fn");
    switch (r.weight) {
      case Weight::kNone:
        out.weights.push_back(1);
        break;
      case Weight::kGroundTruth:
        out.weights.push_back(tp + fn);
        break;
      case Weight::kMatches:
        out.weights.push_back(tp);
        break;
      case Weight::kTrackerBoxes:
        out.weights.push_back(tp + fp);
        break;
    }
  }
  return out;
}

}  // namespace cdkf::dataset
