// The calibration reports of the track confidence model, shared by cdkf fit-confidence and
// cdkf cv: the JSON object of schema/json/common.schema.json#/$defs/calibration and the
// reliability table.
#pragma once

#include <nlohmann/json.hpp>
#include <ostream>
#include <vector>

#include "cdkf/tracker/track_confidence.h"

namespace cdkf::client {

// The share of true samples (0 for none).
double TrueRate(const std::vector<tracker::ConfidenceSample>& samples);

nlohmann::ordered_json CalibrationJson(const tracker::ConfidenceCalibration& c);

// The reliability table (Markdown) and the log-loss and Brier score against the constant.
void PrintCalibration(std::ostream& out, const tracker::ConfidenceCalibration& c);

}  // namespace cdkf::client
