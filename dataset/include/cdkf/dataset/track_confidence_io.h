// The track confidence model's file (models/track_confidence.json) and its training samples.
//
// File: a JSON object
//   {"format": "cdkf-track-confidence/1",
//    "inputs": ["log_hits", "time_since_update", "log_age", "agents", "score", "centre_sigma",
//               "range"],                            the model's inputs, in this order
//    "mean": [7 numbers], "scale": [7 numbers > 0], "weight": [7 numbers], "bias": number,
//    "fit": {...}}                                   free-form provenance (data, sequences,
//                                                    settings, calibration), kept
// p = sigmoid(bias + sum_k weight_k (input_k - mean_k) / scale_k) (tracker/track_confidence.h).
// The shipped model is compiled into the binaries ("confidence": {"model": "builtin"}).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "cdkf/tracker/track_confidence.h"

namespace cdkf::dataset {

// The model as the file's JSON text; `fit` (a JSON object's text, or empty) is stored as "fit".
std::string TrackConfidenceToJson(const tracker::TrackConfidenceModel& model,
                                  const std::string& fit = "");
// InvalidArgument naming `source` and the key for anything but a file as above.
Result<tracker::TrackConfidenceModel> ParseTrackConfidence(const std::string& text,
                                                           const std::string& source);
Result<tracker::TrackConfidenceModel> ReadTrackConfidence(const std::string& path);
// The model shipped in models/track_confidence.json.
Result<tracker::TrackConfidenceModel> BuiltinTrackConfidence();
// The SHA-256 (hex) of the model a configuration's "confidence.model" names: "builtin" the
// compiled-in text, a path the file's bytes.
Result<std::string> TrackConfidenceSha256(const std::string& source);

// Labelled track-frames of the listed sequences of a data set in the V2V4Real layout
// (DIR/label, DIR/detection/<agent>, DIR/seqmap.txt; the agent "ego" is agent 0, the others
// follow in name order): each sequence tracked with `params` (aggregated, as cdkf track does),
// each output track of a frame labelled true when it matches a ground-truth box of its class in
// that frame (tracker::MatchTracksToTruth, IoU >= min_iou; DontCare boxes are not truth).
// `progress` (optional) is called with the frames of each sequence tracked.
Result<std::vector<tracker::ConfidenceSample>> ConfidenceSamplesFromDataset(
    const std::string& dir, const std::vector<std::string>& sequences,
    const tracker::CdkfParams& params, double min_iou,
    const std::function<void(int frames)>& progress = nullptr);

}  // namespace cdkf::dataset
