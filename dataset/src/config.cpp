#include "cdkf/dataset/config.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <variant>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/config_params.h"
#include "cdkf/dataset/text_fields.h"

namespace cdkf::dataset {

// Defined in the build-generated presets_generated.cpp: name -> JSON text of
// configs/presets/<name>.json.
extern const std::vector<std::pair<std::string, std::string>>& EmbeddedPresets();

namespace {

using nlohmann::json;
using tracker::CdkfParams;

// Reads the keys of one JSON object into fields, validating each.
class Reader {
 public:
  Reader(const json& obj, std::string path, std::string source)
      : obj_(obj), path_(std::move(path)), source_(std::move(source)) {}

  Status Bool(const char* key, bool* out) {
    return Get(key, [&](const json& v) -> Status {
      if (!v.is_boolean()) return Bad(key, "must be true or false");
      *out = v.get<bool>();
      return Status::Ok();
    });
  }
  Status Number(const char* key, double lo, double hi, double* out) {
    return Get(key, [&](const json& v) -> Status {
      if (!v.is_number()) return Bad(key, "must be a number");
      const double d = v.get<double>();
      if (!std::isfinite(d) || d < lo || d > hi) {
        return Bad(key, "must be in [" + Fmt(lo) + ", " + Fmt(hi) + "], got " + v.dump());
      }
      *out = d;
      return Status::Ok();
    });
  }
  Status Int(const char* key, int lo, int hi, int* out) {
    return Get(key, [&](const json& v) -> Status {
      if (!v.is_number_integer()) return Bad(key, "must be an integer");
      const long long d = v.get<long long>();
      if (d < lo || d > hi) {
        return Bad(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                            "], got " + v.dump());
      }
      *out = static_cast<int>(d);
      return Status::Ok();
    });
  }
  Status Choice(const char* key, const std::vector<std::string>& choices, std::string* out) {
    return Get(key, [&](const json& v) -> Status {
      if (!v.is_string()) return Bad(key, "must be a string");
      const std::string s = v.get<std::string>();
      for (const auto& c : choices)
        if (s == c) {
          *out = s;
          return Status::Ok();
        }
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
      return Bad(key, "must be one of " + list + ", got \"" + s + "\"");
    });
  }
  Status Text(const char* key, bool may_be_empty, const std::string& error, std::string* out) {
    return Get(key, [&](const json& v) -> Status {
      if (!v.is_string() || (!may_be_empty && v.get<std::string>().empty())) return Bad(key, error);
      *out = v.get<std::string>();
      return Status::Ok();
    });
  }
  // Fails on keys that no call above asked for.
  Status NoUnknownKeys() const {
    for (auto it = obj_.begin(); it != obj_.end(); ++it) {
      if (!seen_.count(it.key())) {
        return Status::InvalidArgument(source_ + ": " + Path(it.key()) + ": unknown key");
      }
    }
    return Status::Ok();
  }
  Status Bad(const std::string& key, const std::string& why) const {
    return Status::InvalidArgument(source_ + ": " + Path(key) + ": " + why);
  }
  // A rule's error "KEY: why" (ConfigParam::then), KEY in this object.
  Status Failed(const Status& rule) const {
    return Status::InvalidArgument(source_ + ": " + Path(rule.message()));
  }

 private:
  template <typename F>
  Status Get(const char* key, F f) {
    seen_.insert(key);
    auto it = obj_.find(key);
    if (it == obj_.end()) return Status::Ok();  // optional: keep the default
    return f(*it);
  }
  std::string Path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  static std::string Fmt(double d) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", d);
    return buf;
  }

  const json& obj_;
  std::string path_;
  std::string source_;
  std::set<std::string> seen_;
};

// Reads one key of the table into its field, then runs the row's rule.
Status ReadParam(Reader& r, const ConfigParam& param) {
  struct Visitor {
    Reader& r;
    const char* key;
    Status operator()(bool* b) const { return r.Bool(key, b); }
    Status operator()(const NumberField& f) const { return r.Number(key, f.lo, f.hi, f.value); }
    Status operator()(const IntegerField& f) const { return r.Int(key, f.lo, f.hi, f.value); }
    Status operator()(const ChoiceField& f) const {
      std::string name = f.get();
      CDKF_RETURN_IF_ERROR(r.Choice(key, f.names, &name));
      f.set(name);
      return Status::Ok();
    }
    Status operator()(const SourceField& f) const {
      std::string name = f.get();
      CDKF_RETURN_IF_ERROR(r.Text(key, false, f.error, &name));
      *f.named = name;
      return Status::Ok();
    }
    Status operator()(const DigestField& f) const {
      std::string ignored;  // ConfigToJson's, recomputed from the weights loaded
      return r.Text(key, f.may_be_empty,
                    f.may_be_empty ? "must be a string" : "must be a non-empty string", &ignored);
    }
  };
  CDKF_RETURN_IF_ERROR(std::visit(Visitor{r, param.key}, param.field));
  if (!param.then) return Status::Ok();
  Status rule = param.then();
  return rule.ok() ? rule : r.Failed(rule);
}

// Reads the rows [begin, end) of the table, those of one section, from the document: from the
// document itself for the top level, else from the section's object when there is one.
Status ReadSection(const json& doc, const std::string& source,
                   const std::vector<ConfigParam>& params, size_t begin, size_t end) {
  const std::string name = params[begin].section;
  const json* obj = &doc;
  if (!name.empty()) {
    auto it = doc.find(name);
    if (it == doc.end()) return Status::Ok();
    if (!it->is_object()) {
      return Status::InvalidArgument(source + ": " + name + ": must be an object");
    }
    obj = &*it;
  }
  Reader r(*obj, name, source);
  for (size_t i = begin; i < end; ++i) CDKF_RETURN_IF_ERROR(ReadParam(r, params[i]));
  // The top level's unknown keys are checked after every section.
  return name.empty() ? Status::Ok() : r.NoUnknownKeys();
}

// Cross-key rules, checked once every key is read.
Status CheckCombination(const std::string& source, const CdkfParams& p) {
  if (!p.error_model) {
    const char* needs = nullptr;
    if (p.anchor_weighting != tracker::AnchorWeighting::kScore)
      needs = "graph_fusion.anchor_weighting";
    else if (p.consistency_gate > 0)
      needs = "graph_fusion.consistency_gate";
    else if (p.representative != tracker::RepresentativeRule::kHighestScore)
      needs = "clustering.representative";
    else if (p.tracker.per_detection_noise)
      needs = "tracker.noise";
    else if (p.tracker.motion == tracker::MotionModel::kLearned && p.tracker.learned &&
             p.tracker.learned->NoiseInput())
      needs = "tracker.weights (a noise-aware gain)";
    if (needs)
      return Status::InvalidArgument(
          source + ": " + needs +
          ": needs an error model (\"error_model\": \"builtin\" or a path)");
  }
  if (!p.confidence.model && p.confidence.min_probability > 0)
    return Status::InvalidArgument(source +
                                   ": confidence.min_probability: needs a model "
                                   "(\"confidence\": {\"model\": \"builtin\"} or a path)");
  if (p.cascade && p.tracker.motion != tracker::MotionModel::kConstantVelocity)
    return Status::InvalidArgument(
        source +
        ": tracker.cascade: sequential per-agent updates need "
        "\"motion\": \"cv\" (the learned filter takes one measurement a frame)");
  return Status::Ok();
}

Status Apply(const json& doc, const std::string& source, CdkfParams* p) {
  const std::vector<ConfigParam> params = ConfigParams(p);
  std::set<std::string> known{"preset", "description"};
  for (size_t begin = 0, end = 0; begin < params.size(); begin = end) {
    const std::string section = params[begin].section;
    while (end < params.size() && params[end].section == section) {
      known.insert(section.empty() ? params[end].key : section);
      ++end;
    }
    CDKF_RETURN_IF_ERROR(ReadSection(doc, source, params, begin, end));
  }
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (!known.count(it.key()))
      return Status::InvalidArgument(source + ": " + it.key() + ": unknown key");
  }
  return CheckCombination(source, *p);
}

Result<CdkfParams> Parse(const std::string& text, const std::string& source, int depth) {
  CDKF_ASSIGN_OR_RETURN(const json doc, ParseJson(text, source));
  if (!doc.is_object()) return Status::InvalidArgument(source + ": must be a JSON object");
  CdkfParams params;
  if (auto it = doc.find("preset"); it != doc.end()) {
    if (!it->is_string()) return Status::InvalidArgument(source + ": preset: must be a string");
    if (depth > 4) return Status::InvalidArgument(source + ": preset: presets nest too deeply");
    const std::string name = it->get<std::string>();
    const std::string* base = nullptr;
    for (const auto& [n, t] : EmbeddedPresets())
      if (n == name) base = &t;
    if (!base) {
      std::string list;
      for (const auto& n : PresetNames()) list += (list.empty() ? "" : ", ") + n;
      return Status::InvalidArgument(source + ": preset: unknown preset \"" + name + "\" (" + list +
                                     ")");
    }
    if (name != source) {
      CDKF_ASSIGN_OR_RETURN(CdkfParams b, Parse(*base, name, depth + 1));
      params = b;
    }
  }
  CDKF_RETURN_IF_ERROR(Apply(doc, source, &params));
  return params;
}

}  // namespace

std::vector<std::string> PresetNames() {
  std::vector<std::string> names;
  for (const auto& [n, t] : EmbeddedPresets()) names.push_back(n);
  return names;
}

Result<CdkfParams> PresetByName(const std::string& name) {
  for (const auto& [n, t] : EmbeddedPresets())
    if (n == name) return Parse(t, n, 0);
  std::string list;
  for (const auto& n : PresetNames()) list += (list.empty() ? "" : ", ") + n;
  return Status::InvalidArgument("unknown preset '" + name + "' (" + list + ")");
}

Result<CdkfParams> ParseConfig(const std::string& json_text, const std::string& source) {
  return Parse(json_text, source, 0);
}

Result<CdkfParams> LoadConfigFile(const std::string& path) {
  CDKF_ASSIGN_OR_RETURN(std::vector<std::string> lines, ReadLines(path));
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  return Parse(text, path, 0);
}

std::string ConfigToJson(const CdkfParams& p) {
  struct Visitor {
    std::optional<json> operator()(bool* b) const { return json(*b); }
    std::optional<json> operator()(const NumberField& f) const { return json(*f.value); }
    std::optional<json> operator()(const IntegerField& f) const { return json(*f.value); }
    std::optional<json> operator()(const ChoiceField& f) const { return json(f.get()); }
    std::optional<json> operator()(const SourceField& f) const { return json(f.get()); }
    std::optional<json> operator()(const DigestField& f) const {
      std::optional<std::string> sha = f.get();
      if (!sha) return std::nullopt;
      return json(*sha);
    }
  };
  CdkfParams read = p;  // the table binds a struct it may set; writing only reads it
  json doc = json::object();
  for (const ConfigParam& param : ConfigParams(&read)) {
    if (param.written && !param.written()) continue;
    std::optional<json> value = std::visit(Visitor{}, param.field);
    if (!value) continue;
    if (*param.section) {
      doc[param.section][param.key] = std::move(*value);
    } else {
      doc[param.key] = std::move(*value);
    }
  }
  return doc.dump(2) + "\n";
}

}  // namespace cdkf::dataset
