// Tracker configuration files: JSON documents that set CdkfParams (cdkf_pipeline.h).
//
// One loader validates every key once: an unknown key, a value of the wrong type or out of range
// is an InvalidArgument naming the source and the key path ("cdkf.json: tracker.max_age: must be
// in [1, 1000], got 0"). Keys that a file leaves out keep the defaults of the named preset given by
// its "preset" key, or the struct defaults when there is none. The named presets (the rows of the
// paper's Table II and the baselines) are the files configs/presets/<name>.json, compiled into
// the binary, so `--preset NAME` needs no files at run time.
//
// Every key, with its type, default, range, unit and meaning, is a row of the table of
// config_params.h (ConfigParams), which drives reading, validation and ConfigToJson; the
// reference configs/README.md is generated from it (`cdkf track --print-config-reference`).
// The rules that weigh boxes by their errors (inverse_variance, consistency_gate > 0, a
// representative other than highest_score, noise error_model, learned weights whose gain takes
// the measurement noise, such as builtin-noise) need an error model; cascade needs motion "cv";
// confidence.min_probability > 0 needs a confidence model. They are checked after every key is
// read.
// ConfigToJson writes the identity of the weights files the configuration uses, the SHA-256
// keys error_model_sha256, tracker.weights_sha256 (only with motion "learned") and
// confidence.model_sha256 (the section "confidence" is written only when a model is on). A
// document read back may hold them (a stored run's configuration): they are taken from the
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
