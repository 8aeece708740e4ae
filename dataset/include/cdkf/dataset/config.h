// Tracker configuration files: JSON documents that set CdkfParams (cdkf_pipeline.h).
//
// One loader validates every key once: an unknown key, a value of the wrong type or out of range
// is an InvalidArgument naming the source and the key path ("cdkf.json: tracker.max_age: must be
// >= 1, got 0"). Keys that a file leaves out keep the defaults of the named preset given by its
// "preset" key, or the struct defaults when there is none. The named presets (the rows of the
// paper's Table II and the baselines) are the files configs/presets/<name>.json, compiled into
// the binary, so `--preset NAME` needs no files at run time.
//
// Schema (every key optional):
//   preset: string                         start from this preset
//   error_model: "none"|"builtin"|PATH     the detections' localization error model
//                                          (fusion/error_model.h, models/error_model.json)
//   graph_fusion: {enabled, ciou_threshold, gating, min_edge_weight, edge_scale_m,
//                  cross_agent_factor, anchor_weight, regularization,
//                  anchor_weighting: "score"|"inverse_variance"|"best_localized",
//                  consistency_gate, disputed_score_factor}
//   clustering:   {enabled, eps_m, min_points, confidence_boost,
//                  representative: "highest_score"|"best_localized"|"fused"}
//   tracker:      {motion: "cv"|"learned", weights: "builtin"|"builtin-noise"|PATH,
//                  affinity: "giou"|"ciou",
//                  threshold, gating, min_hits, max_age, p0_box, p0_velocity, q_box, q_velocity,
//                  r, noise: "fixed"|"error_model", noise_scale, cascade}
// The rules that weigh boxes by their errors (inverse_variance, consistency_gate > 0, a
// representative other than highest_score, noise error_model, learned weights whose gain takes
// the measurement noise, such as builtin-noise) need an error model; cascade needs
// motion "cv". Both are checked after every key is read.
//   wavelet:      {enabled, window, levels, alpha, feedback, detrend}
//   confidence:   {model: "none"|"builtin"|PATH, min_probability, hold_until_confirmed}
//                                          the track confidence model
//                                          (tracker/track_confidence.h, models/
//                                          track_confidence.json): each output's score is its
//                                          probability of being a true object, and tracks below
//                                          min_probability (in [0, 1]; > 0 needs a model) are not
//                                          output in that frame. Off ("none") by default.
// Written by ConfigToJson, the identity of the weights files the configuration uses:
//   error_model_sha256                     SHA-256 (hex) of the error model's file, or of the
//                                          compiled-in one for "builtin"; only with a model
//   tracker.weights_sha256                 the same of the learned filter's weights; only with
//                                          motion "learned"
//   confidence.model_sha256                the same of the track confidence model; the section
//                                          "confidence" is written only when a model is on
// A document read back may hold them (a stored run's configuration): they are taken from the
// weights that are loaded, never from the document, so they are read as strings and ignored.
#pragma once

#include <string>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::dataset {

// Names of the compiled-in presets, in Table II order.
std::vector<std::string> PresetNames();

Result<tracker::CdkfParams> PresetByName(const std::string& name);

// Parses a configuration document; `source` names it in errors.
Result<tracker::CdkfParams> ParseConfig(const std::string& json_text, const std::string& source);
Result<tracker::CdkfParams> LoadConfigFile(const std::string& path);

// The complete configuration as a JSON document (for --print-config, and what a run stores);
// ParseConfig of it gives the same parameters back. With the SHA-256 of the weights it uses
// (error_model_sha256, tracker.weights_sha256), hashed when called: left out for a file that can
// no longer be read.
std::string ConfigToJson(const tracker::CdkfParams& params);

}  // namespace cdkf::dataset
