#include "cdkf/dataset/config.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/error_model_io.h"
#include "cdkf/dataset/learned_kf_io.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/dataset/track_confidence_io.h"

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
  Status String(const char* key, std::string* out) {
    return Get(key, [&](const json& v) -> Status {
      if (!v.is_string() || v.get<std::string>().empty()) return Bad(key, "must be a non-empty string");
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

 private:
  template <typename F>
  Status Get(const char* key, F f) {
    seen_.insert(key);
    auto it = obj_.find(key);
    if (it == obj_.end()) return Status::Ok();  // optional: keep the default
    return f(*it);
  }
  std::string Path(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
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

Status Section(const json& doc, const char* name, const std::string& source,
               const std::function<Status(Reader&)>& body, std::set<std::string>* seen) {
  seen->insert(name);
  auto it = doc.find(name);
  if (it == doc.end()) return Status::Ok();
  if (!it->is_object()) {
    return Status::InvalidArgument(source + ": " + name + ": must be an object");
  }
  Reader r(*it, name, source);
  CDKF_RETURN_IF_ERROR(body(r));
  return r.NoUnknownKeys();
}

// The names of an enum's values in configuration files, in the order error messages list them.
template <typename E>
struct EnumName {
  const char* name;
  E value;
};
constexpr EnumName<tracker::AnchorWeighting> kAnchorWeightings[] = {
    {"score", tracker::AnchorWeighting::kScore},
    {"inverse_variance", tracker::AnchorWeighting::kInverseVariance},
    {"best_localized", tracker::AnchorWeighting::kBestLocalized}};
constexpr EnumName<tracker::RepresentativeRule> kRepresentativeRules[] = {
    {"highest_score", tracker::RepresentativeRule::kHighestScore},
    {"best_localized", tracker::RepresentativeRule::kBestLocalized},
    {"fused", tracker::RepresentativeRule::kFused}};

template <typename E, size_t N>
const char* NameOf(const EnumName<E> (&names)[N], E value) {
  for (const EnumName<E>& n : names)
    if (n.value == value) return n.name;
  return names[0].name;
}

// Reads `key` as one of the names of `names` into *out (kept when the key is absent).
template <typename E, size_t N>
Status EnumKey(Reader& r, const char* key, const EnumName<E> (&names)[N], E* out) {
  std::vector<std::string> choices;
  for (const EnumName<E>& n : names) choices.push_back(n.name);
  std::string name = NameOf(names, *out);
  CDKF_RETURN_IF_ERROR(r.Choice(key, choices, &name));
  for (const EnumName<E>& n : names)
    if (name == n.name) *out = n.value;
  return Status::Ok();
}

// The top-level "error_model" key: "none", "builtin" or a path to a model file.
Status ErrorModelKey(const json& doc, const std::string& source, CdkfParams* p) {
  auto it = doc.find("error_model");
  if (it == doc.end()) return Status::Ok();
  if (!it->is_string() || it->get<std::string>().empty())
    return Status::InvalidArgument(source + ": error_model: must be \"none\", \"builtin\" or a path");
  const std::string name = it->get<std::string>();
  if (name == "none") {
    p->error_model.reset();
    p->error_model_source.clear();
    return Status::Ok();
  }
  if (p->error_model && name == p->error_model_source) return Status::Ok();
  Result<DetectionErrorModel> m = name == "builtin" ? BuiltinErrorModel() : ReadErrorModel(name);
  if (!m.ok()) return Status::InvalidArgument(source + ": error_model: " + m.status().message());
  p->error_model = std::make_shared<DetectionErrorModel>(std::move(*m));
  p->error_model_source = name;
  return Status::Ok();
}

// The "confidence" section: the track confidence model ("none", "builtin" or a path) and the
// output policy (min_probability, hold_until_confirmed).
Status ConfidenceSection(Reader& r, CdkfParams* p) {
  tracker::TrackConfidenceParams& c = p->confidence;
  std::string model = c.model ? c.source : "none";
  CDKF_RETURN_IF_ERROR(r.String("model", &model));
  std::string ignored_sha256;  // ConfigToJson's, recomputed from the model loaded
  CDKF_RETURN_IF_ERROR(r.String("model_sha256", &ignored_sha256));
  // "none" switches the whole policy off, also a preset's (cdkf's): only a threshold given beside
  // it is kept, and refused by CheckCombination.
  if (model == "none") c = tracker::TrackConfidenceParams{};
  CDKF_RETURN_IF_ERROR(r.Number("min_probability", 0, 1, &c.min_probability));
  CDKF_RETURN_IF_ERROR(r.Bool("hold_until_confirmed", &c.hold_until_confirmed));
  if (model == "none") return Status::Ok();
  if (c.model && model == c.source) return Status::Ok();
  Result<tracker::TrackConfidenceModel> m =
      model == "builtin" ? BuiltinTrackConfidence() : ReadTrackConfidence(model);
  if (!m.ok()) return r.Bad("model", m.status().message());
  c.model = std::make_shared<tracker::TrackConfidenceModel>(std::move(*m));
  c.source = model;
  return Status::Ok();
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
      return Status::InvalidArgument(source + ": " + needs +
                                     ": needs an error model (\"error_model\": \"builtin\" or a path)");
  }
  if (!p.confidence.model && p.confidence.min_probability > 0)
    return Status::InvalidArgument(source +
                                   ": confidence.min_probability: needs a model "
                                   "(\"confidence\": {\"model\": \"builtin\"} or a path)");
  if (p.cascade && p.tracker.motion != tracker::MotionModel::kConstantVelocity)
    return Status::InvalidArgument(source +
                                   ": tracker.cascade: sequential per-agent updates need "
                                   "\"motion\": \"cv\" (the learned filter takes one measurement a frame)");
  return Status::Ok();
}

Status Apply(const json& doc, const std::string& source, CdkfParams* p) {
  std::set<std::string> seen{"preset", "description", "error_model", "error_model_sha256"};
  if (auto it = doc.find("error_model_sha256"); it != doc.end() && !it->is_string()) {
    return Status::InvalidArgument(source + ": error_model_sha256: must be a string");
  }
  CDKF_RETURN_IF_ERROR(ErrorModelKey(doc, source, p));
  CDKF_RETURN_IF_ERROR(Section(doc, "graph_fusion", source, [&](Reader& r) -> Status {
    CDKF_RETURN_IF_ERROR(r.Bool("enabled", &p->graph_fusion));
    CDKF_RETURN_IF_ERROR(r.Number("ciou_threshold", -2, 1, &p->cross_agent_ciou_threshold));
    CDKF_RETURN_IF_ERROR(r.Bool("gating", &p->cross_agent_gating));
    CDKF_RETURN_IF_ERROR(r.Number("min_edge_weight", 0, 0.5, &p->laplacian.min_edge_weight));
    CDKF_RETURN_IF_ERROR(r.Number("edge_scale_m", -1, 1e4, &p->laplacian.edge_scale));
    CDKF_RETURN_IF_ERROR(r.Number("cross_agent_factor", 0, 1e3, &p->laplacian.cross_agent_factor));
    CDKF_RETURN_IF_ERROR(r.Number("anchor_weight", 0, 1e6, &p->laplacian.anchor_weight));
    CDKF_RETURN_IF_ERROR(EnumKey(r, "anchor_weighting", kAnchorWeightings, &p->anchor_weighting));
    CDKF_RETURN_IF_ERROR(r.Number("consistency_gate", 0, 1e6, &p->consistency_gate));
    CDKF_RETURN_IF_ERROR(r.Number("disputed_score_factor", 0, 1, &p->disputed_score_factor));
    return r.Number("regularization", 1e-9, 1e3, &p->laplacian.regularization);
  }, &seen));
  CDKF_RETURN_IF_ERROR(Section(doc, "clustering", source, [&](Reader& r) -> Status {
    CDKF_RETURN_IF_ERROR(r.Bool("enabled", &p->clustering));
    CDKF_RETURN_IF_ERROR(r.Number("eps_m", 0, 100, &p->dbscan_eps));
    CDKF_RETURN_IF_ERROR(r.Int("min_points", 1, 100, &p->dbscan_min_points));
    CDKF_RETURN_IF_ERROR(EnumKey(r, "representative", kRepresentativeRules, &p->representative));
    return r.Bool("confidence_boost", &p->confidence_boost);
  }, &seen));
  CDKF_RETURN_IF_ERROR(Section(doc, "tracker", source, [&](Reader& r) -> Status {
    std::string motion = p->tracker.motion == tracker::MotionModel::kLearned ? "learned" : "cv";
    CDKF_RETURN_IF_ERROR(r.Choice("motion", {"cv", "learned"}, &motion));
    std::string weights = p->tracker.learned_source.empty() ? "builtin" : p->tracker.learned_source;
    CDKF_RETURN_IF_ERROR(r.String("weights", &weights));
    std::string ignored_sha256;  // ConfigToJson's, recomputed from the weights loaded
    CDKF_RETURN_IF_ERROR(r.String("weights_sha256", &ignored_sha256));
    if (motion == "learned") {
      if (!p->tracker.learned || weights != p->tracker.learned_source) {
        Result<filter::LearnedKfWeights> w = weights == "builtin"         ? BuiltinLearnedKf()
                                             : weights == "builtin-noise" ? BuiltinLearnedKfNoise()
                                                                          : ReadLearnedKf(weights);
        if (!w.ok()) return r.Bad("weights", w.status().message());
        p->tracker.learned = std::make_shared<filter::LearnedKfWeights>(std::move(*w));
      }
      p->tracker.motion = tracker::MotionModel::kLearned;
    } else {
      p->tracker.motion = tracker::MotionModel::kConstantVelocity;
      p->tracker.learned.reset();
    }
    p->tracker.learned_source = weights;
    std::string affinity = p->tracker.affinity == tracker::Affinity::kCiou3d ? "ciou" : "giou";
    CDKF_RETURN_IF_ERROR(r.Choice("affinity", {"giou", "ciou"}, &affinity));
    p->tracker.affinity = affinity == "ciou" ? tracker::Affinity::kCiou3d : tracker::Affinity::kGiou3d;
    CDKF_RETURN_IF_ERROR(r.Number("threshold", -2, 1, &p->tracker.giou_threshold));
    CDKF_RETURN_IF_ERROR(r.Bool("gating", &p->tracker.gating));
    if (p->tracker.gating && p->tracker.affinity != tracker::Affinity::kCiou3d) {
      return r.Bad("gating", "spatial gating needs \"affinity\": \"ciou\"");
    }
    CDKF_RETURN_IF_ERROR(r.Int("min_hits", 0, 1000, &p->tracker.min_hits));
    CDKF_RETURN_IF_ERROR(r.Int("max_age", 1, 1000, &p->tracker.max_age));
    CDKF_RETURN_IF_ERROR(r.Number("p0_box", 1e-9, 1e9, &p->tracker.p0_box));
    CDKF_RETURN_IF_ERROR(r.Number("p0_velocity", 1e-9, 1e9, &p->tracker.p0_velocity));
    CDKF_RETURN_IF_ERROR(r.Number("q_box", 1e-12, 1e9, &p->tracker.q_box));
    CDKF_RETURN_IF_ERROR(r.Number("q_velocity", 1e-12, 1e9, &p->tracker.q_velocity));
    std::string noise = p->tracker.per_detection_noise ? "error_model" : "fixed";
    CDKF_RETURN_IF_ERROR(r.Choice("noise", {"fixed", "error_model"}, &noise));
    p->tracker.per_detection_noise = noise == "error_model";
    CDKF_RETURN_IF_ERROR(r.Number("noise_scale", 1e-6, 1e6, &p->tracker.noise_scale));
    CDKF_RETURN_IF_ERROR(r.Bool("cascade", &p->cascade));
    return r.Number("r", 1e-9, 1e9, &p->tracker.r);
  }, &seen));
  CDKF_RETURN_IF_ERROR(Section(doc, "wavelet", source, [&](Reader& r) -> Status {
    CDKF_RETURN_IF_ERROR(r.Bool("enabled", &p->tracker.wavelet.enabled));
    CDKF_RETURN_IF_ERROR(r.Int("window", 4, 1024, &p->tracker.wavelet.window));
    CDKF_RETURN_IF_ERROR(r.Int("levels", 1, 10, &p->tracker.wavelet.levels));
    CDKF_RETURN_IF_ERROR(r.Number("alpha", 0, 100, &p->tracker.wavelet.alpha));
    CDKF_RETURN_IF_ERROR(r.Bool("feedback", &p->tracker.wavelet.feedback));
    return r.Bool("detrend", &p->tracker.wavelet.detrend);
  }, &seen));
  CDKF_RETURN_IF_ERROR(Section(doc, "confidence", source, [&](Reader& r) -> Status {
    return ConfidenceSection(r, p);
  }, &seen));
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (!seen.count(it.key())) return Status::InvalidArgument(source + ": " + it.key() + ": unknown key");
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
      return Status::InvalidArgument(source + ": preset: unknown preset \"" + name + "\" (" +
                                     list + ")");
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
  json doc = {
      {"error_model", p.error_model ? p.error_model_source : std::string("none")},
      {"graph_fusion",
       {{"enabled", p.graph_fusion},
        {"ciou_threshold", p.cross_agent_ciou_threshold},
        {"gating", p.cross_agent_gating},
        {"min_edge_weight", p.laplacian.min_edge_weight},
        {"edge_scale_m", p.laplacian.edge_scale},
        {"cross_agent_factor", p.laplacian.cross_agent_factor},
        {"anchor_weight", p.laplacian.anchor_weight},
        {"anchor_weighting", NameOf(kAnchorWeightings, p.anchor_weighting)},
        {"consistency_gate", p.consistency_gate},
        {"disputed_score_factor", p.disputed_score_factor},
        {"regularization", p.laplacian.regularization}}},
      {"clustering",
       {{"enabled", p.clustering},
        {"eps_m", p.dbscan_eps},
        {"min_points", p.dbscan_min_points},
        {"representative", NameOf(kRepresentativeRules, p.representative)},
        {"confidence_boost", p.confidence_boost}}},
      {"tracker",
       {{"motion", p.tracker.motion == tracker::MotionModel::kLearned ? "learned" : "cv"},
        {"weights", p.tracker.learned_source.empty() ? "builtin" : p.tracker.learned_source},
        {"affinity", p.tracker.affinity == tracker::Affinity::kCiou3d ? "ciou" : "giou"},
        {"threshold", p.tracker.giou_threshold},
        {"gating", p.tracker.gating},
        {"min_hits", p.tracker.min_hits},
        {"max_age", p.tracker.max_age},
        {"p0_box", p.tracker.p0_box},
        {"p0_velocity", p.tracker.p0_velocity},
        {"q_box", p.tracker.q_box},
        {"q_velocity", p.tracker.q_velocity},
        {"noise", p.tracker.per_detection_noise ? "error_model" : "fixed"},
        {"noise_scale", p.tracker.noise_scale},
        {"cascade", p.cascade},
        {"r", p.tracker.r}}},
      {"wavelet",
       {{"enabled", p.tracker.wavelet.enabled},
        {"window", p.tracker.wavelet.window},
        {"levels", p.tracker.wavelet.levels},
        {"alpha", p.tracker.wavelet.alpha},
        {"feedback", p.tracker.wavelet.feedback},
        {"detrend", p.tracker.wavelet.detrend}}}};
  if (p.error_model) {
    Result<std::string> sha = ErrorModelSha256(p.error_model_source);
    if (sha.ok()) doc["error_model_sha256"] = *sha;
  }
  if (p.confidence.model) {  // left out when off, so that a configuration without it is unchanged
    doc["confidence"] = {{"model", p.confidence.source},
                         {"min_probability", p.confidence.min_probability},
                         {"hold_until_confirmed", p.confidence.hold_until_confirmed}};
    Result<std::string> sha = TrackConfidenceSha256(p.confidence.source);
    if (sha.ok()) doc["confidence"]["model_sha256"] = *sha;
  }
  if (p.tracker.motion == tracker::MotionModel::kLearned) {
    Result<std::string> sha =
        LearnedKfSha256(p.tracker.learned_source.empty() ? "builtin" : p.tracker.learned_source);
    if (sha.ok()) doc["tracker"]["weights_sha256"] = *sha;
  }
  return doc.dump(2) + "\n";
}

}  // namespace cdkf::dataset
