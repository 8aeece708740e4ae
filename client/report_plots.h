// The charts of cdkf report (pure: JSON documents in, SVG text out):
//   SweepSvg    sMOTA and MOTA against recall (one evaluation's sweep), the operating point
//               (the best-MOTA threshold, where MOTA, MOTP and the counts are taken) marked
//   AlphaSvg    TrackEval's HOTA, DetA and AssA against the localization threshold alpha
//   MetricsSvg  each metric of several runs side by side, with the per-sequence spread of each
//               (the interquartile range of the metric over the sequences) as error bars
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace cdkf::client {

std::string SweepSvg(const std::string& tag, const std::string& what, const nlohmann::json& rows,
                     const nlohmann::json& best);
std::string AlphaSvg(const std::string& tag, const std::string& what, const nlohmann::json& a);

struct RunMetrics {
  std::string name;
  const nlohmann::json* overall = nullptr;          // the protocol's overall block
  std::vector<const nlohmann::json*> per_sequence;  // the protocol's block of each sequence
};
// `metrics`: {key, heading} of percentages, drawn on one [%] axis.
std::string MetricsSvg(const std::string& id, const std::string& title,
                       const std::vector<std::pair<const char*, const char*>>& metrics,
                       const std::vector<RunMetrics>& runs);

// The 25th and 75th percentile of `values` (linear interpolation), for the spread of a metric
// over the sequences. REQUIRES: !values.empty().
std::pair<double, double> Quartiles(std::vector<double> values);

}  // namespace cdkf::client
