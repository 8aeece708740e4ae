// The calibration reports of the track confidence model (cdkf fit-confidence, cdkf cv).
#include "confidence_report.h"

#include <cstdio>

namespace cdkf::client {

// The share of true samples (0 for none).
double TrueRate(const std::vector<tracker::ConfidenceSample>& samples) {
  if (samples.empty()) return 0;
  int64_t trues = 0;
  for (const tracker::ConfidenceSample& s : samples) trues += s.label ? 1 : 0;
  return static_cast<double>(trues) / static_cast<double>(samples.size());
}

nlohmann::ordered_json CalibrationJson(const tracker::ConfidenceCalibration& c) {
  nlohmann::ordered_json bins = nlohmann::ordered_json::array();
  for (int k = 0; k < tracker::kReliabilityBins; ++k) {
    const tracker::ReliabilityBin& b = c.bins[static_cast<size_t>(k)];
    bins.push_back({{"lo", static_cast<double>(k) / tracker::kReliabilityBins},
                    {"hi", static_cast<double>(k + 1) / tracker::kReliabilityBins},
                    {"count", b.count},
                    {"mean_predicted", b.mean_predicted},
                    {"observed_rate", b.observed_rate}});
  }
  return {{"samples", c.samples},
          {"base_rate", c.base_rate},
          {"log_loss", c.log_loss},
          {"brier", c.brier},
          {"log_loss_constant", c.log_loss_constant},
          {"brier_constant", c.brier_constant},
          {"reliability", bins}};
}

void PrintCalibration(std::ostream& out, const tracker::ConfidenceCalibration& c) {
  char line[160];
  out << "| predicted | track-frames | mean predicted | observed true rate |\n";
  out << "|---|---|---|---|\n";
  for (int k = 0; k < tracker::kReliabilityBins; ++k) {
    const tracker::ReliabilityBin& b = c.bins[static_cast<size_t>(k)];
    std::snprintf(line, sizeof(line), "| [%.1f, %.1f%s | %lld | %.3f | %.3f |\n",
                  static_cast<double>(k) / tracker::kReliabilityBins,
                  static_cast<double>(k + 1) / tracker::kReliabilityBins,
                  k + 1 == tracker::kReliabilityBins ? "]" : ")", static_cast<long long>(b.count),
                  b.mean_predicted, b.observed_rate);
    out << line;
  }
  std::snprintf(line, sizeof(line),
                "\nlog-loss %.4f (constant %.4f), Brier %.4f (constant %.4f), constant = the "
                "training true rate %.4f\n",
                c.log_loss, c.log_loss_constant, c.brier, c.brier_constant, c.base_rate);
  out << line;
}

}  // namespace cdkf::client
