// The detection error model's file (models/error_model.json) and its training samples.
//
// File: a JSON object
//   {"format": "cdkf-error-model/1",
//    "ego":         {"samples": N, "x": [a, b, c], "y": [...], "z": [...], "yaw": [...],
//                    "l": [...], "w": [...], "h": [...]},
//    "cooperative": {... the same ...},
//    "fit": {...}}                      free-form provenance (data, sequences, settings), kept
// where log sigma_k = a + b range + c (1 - score) (fusion/error_model.h). The shipped model is
// compiled into the binaries ("error_model": "builtin" in a tracker configuration).
#pragma once

#include <string>
#include <vector>

#include "cdkf/dataset/scene_sim.h"
#include "cdkf/fusion/error_model.h"
#include "cdkf/status.h"

namespace cdkf::dataset {

// The model as the file's JSON text; `fit` (a JSON object's text, or empty) is stored as "fit".
std::string ErrorModelToJson(const DetectionErrorModel& model, const std::string& fit = "");
Result<DetectionErrorModel> ParseErrorModel(const std::string& text, const std::string& source);
Result<DetectionErrorModel> ReadErrorModel(const std::string& path);
// The model shipped in models/error_model.json.
Result<DetectionErrorModel> BuiltinErrorModel();
// The SHA-256 (hex) of the error model a configuration's "error_model" names: "builtin" the
// compiled-in text (models/error_model.json as the build took it), a path the file's bytes.
Result<std::string> ErrorModelSha256(const std::string& source);

// Matched (detection, ground truth) pairs of the listed sequences of a data set in the
// V2V4Real layout (DIR/label, DIR/detection/<agent>; the agent "ego" is agent 0, the others
// follow in name order): per frame and agent, Hungarian matching on 3D IoU, a pair kept at
// IoU >= min_iou. The boxes are in the ego frame without the agents' poses, so every range is
// measured from the ego (the documented proxy of error_model.h).
Result<std::vector<ErrorSample>> ErrorSamplesFromDataset(const std::string& dir,
                                                         const std::vector<std::string>& sequences,
                                                         double min_iou = 0.1);

// The same from simulated sequences: each true detection with its own ground truth. `local`
// true: the boxes in the detecting agent's frame against the car seen from that agent (the
// detector's own error); false: the boxes in the ego frame through the reported pose against the
// ego-frame labels (the error the pipeline sees, pose error included). Ranges are from the
// detecting agent's sensor either way.
std::vector<ErrorSample> ErrorSamplesFromSimulation(const std::vector<SimSequence>& sequences,
                                                    double sensor_height, bool local);

}  // namespace cdkf::dataset
