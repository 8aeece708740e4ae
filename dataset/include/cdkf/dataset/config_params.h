// The keys of a tracker configuration document (config.h), declared once: one table row per key
// with the CdkfParams field it sets, its type, its valid range, its unit and its meaning. The
// table drives reading a document (ParseConfig: types, ranges, the rules between the keys of a
// section, loading the weights files the keys name), writing one (ConfigToJson, --print-config,
// a run's stored configuration) and the parameter reference configs/README.md (ConfigReference,
// `cdkf track --print-config-reference`). A new parameter is a field of its core struct and one
// row of ConfigParams.
//
// The table is bound to one CdkfParams (as server_config.h's ServerOptions is to a ServerConfig):
// reading a row sets that struct's field, writing one reads it. Not thread-safe; build one table
// per document.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::dataset {

// A finite number in [lo, hi].
struct NumberField {
  double* value;
  double lo, hi;
};
// An integer in [lo, hi].
struct IntegerField {
  int* value;
  int lo, hi;
};
// One of a list of names (an enum's values, or the two settings of a switch).
struct ChoiceField {
  std::vector<std::string> names;  // in the order an error lists them
  std::function<std::string()> get;
  std::function<void(const std::string&)> set;
};
// A non-empty string naming a weights file ("builtin", a path; "none" where the weights are
// optional), loaded by a rule of the table once the keys it depends on are read.
struct SourceField {
  std::function<std::string()> get;
  std::string* named;  // where reading puts the name, for the rule that loads it
  const char* values;  // what the reference lists: "`none`, `builtin` or a path"
  const char* error;   // the error for a value that is not a non-empty string
};
// The SHA-256 (hex) of a weights file in use, written by ConfigToJson (nullopt: left out, for a
// file that can no longer be read). A document read back may hold it (a stored run's
// configuration): it is read as a string and ignored, the identity being that of the weights
// loaded.
struct DigestField {
  std::function<std::optional<std::string>()> get;
  bool may_be_empty;  // the top-level key takes any string, the nested ones a non-empty one
};
using ConfigField =
    std::variant<bool*, NumberField, IntegerField, ChoiceField, SourceField, DigestField>;

struct ConfigParam {
  const char* section;  // "graph_fusion", ...; "" for a top-level key
  const char* key;
  ConfigField field;
  const char* unit;     // SI unit, "" for none
  const char* meaning;  // one line, for the reference
  // Run after the key is read, whether or not the document gives it (when its section is
  // there): a rule between this key and the keys above it, or loading the weights they name.
  // Fails with InvalidArgument "KEY: why", KEY being a key of the row's section.
  std::function<Status()> then = nullptr;
  // Whether ConfigToJson writes the key; null: always.
  std::function<bool()> written = nullptr;
};

// The table, bound to the fields of *params, in reading order: the top-level keys, then the
// sections graph_fusion, clustering, tracker, wavelet and confidence, each section's rows
// together. The order decides which error a document with several is refused with.
std::vector<ConfigParam> ConfigParams(tracker::CdkfParams* params);

// The parameter reference (configs/README.md): a Markdown table per section of every key with
// its type, its default (the struct defaults, a document without "preset"), its range, its unit
// and its meaning.
std::string ConfigReference();

}  // namespace cdkf::dataset
