#include "cdkf/dataset/config_params.h"

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/error_model_io.h"
#include "cdkf/dataset/learned_kf_io.h"
#include "cdkf/dataset/track_confidence_io.h"

namespace cdkf::dataset {
namespace {

using tracker::CdkfParams;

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
constexpr EnumName<tracker::MotionModel> kMotionModels[] = {
    {"cv", tracker::MotionModel::kConstantVelocity}, {"learned", tracker::MotionModel::kLearned}};
constexpr EnumName<tracker::Affinity> kAffinities[] = {{"giou", tracker::Affinity::kGiou3d},
                                                       {"ciou", tracker::Affinity::kCiou3d}};
constexpr EnumName<bool> kNoiseSources[] = {{"fixed", false}, {"error_model", true}};

// A choice between the names of `names` for *value (the first name for a value not listed).
template <typename E, size_t N>
ChoiceField Choice(E* value, const EnumName<E> (&names)[N]) {
  const EnumName<E>* table = names;
  ChoiceField f;
  for (const EnumName<E>& n : names) f.names.push_back(n.name);
  f.get = [value, table] {
    for (size_t i = 0; i < N; ++i)
      if (table[i].value == *value) return std::string(table[i].name);
    return std::string(table[0].name);
  };
  f.set = [value, table](const std::string& name) {
    for (size_t i = 0; i < N; ++i)
      if (name == table[i].name) *value = table[i].value;
  };
  return f;
}

Status KeyError(const char* key, const std::string& why) {
  return Status::InvalidArgument(std::string(key) + ": " + why);
}

// What a document names of the weights files, read with the other keys and loaded by the rule
// of the table that follows the keys they depend on.
struct NamedWeights {
  std::string error_model;  // error_model
  std::string weights;      // tracker.weights
  std::string confidence;   // confidence.model
};

// error_model: "none" switches the model off; a name already loaded is kept.
Status UseErrorModel(const std::string& name, CdkfParams* p) {
  if (name == "none") {
    p->error_model.reset();
    p->error_model_source.clear();
    return Status::Ok();
  }
  if (p->error_model && name == p->error_model_source) return Status::Ok();
  Result<DetectionErrorModel> m = name == "builtin" ? BuiltinErrorModel() : ReadErrorModel(name);
  if (!m.ok()) return KeyError("error_model", m.status().message());
  p->error_model = std::make_shared<DetectionErrorModel>(std::move(*m));
  p->error_model_source = name;
  return Status::Ok();
}

// tracker.motion and tracker.weights: the learned filter's weights, loaded unless already.
Status UseLearnedWeights(const std::string& weights, tracker::Ab3dmotParams* t) {
  if (t->motion == tracker::MotionModel::kLearned) {
    if (!t->learned || weights != t->learned_source) {
      Result<filter::LearnedKfWeights> w = weights == "builtin"         ? BuiltinLearnedKf()
                                           : weights == "builtin-noise" ? BuiltinLearnedKfNoise()
                                                                        : ReadLearnedKf(weights);
      if (!w.ok()) return KeyError("weights", w.status().message());
      t->learned = std::make_shared<filter::LearnedKfWeights>(std::move(*w));
    }
  } else {
    t->learned.reset();
  }
  t->learned_source = weights;
  return Status::Ok();
}

// confidence.model, once the policy keys are read: the model loaded unless already ("none"
// switched the whole policy off before they were read).
Status UseConfidenceModel(const std::string& model, tracker::TrackConfidenceParams* c) {
  if (model == "none") return Status::Ok();
  if (c->model && model == c->source) return Status::Ok();
  Result<tracker::TrackConfidenceModel> m =
      model == "builtin" ? BuiltinTrackConfidence() : ReadTrackConfidence(model);
  if (!m.ok()) return KeyError("model", m.status().message());
  c->model = std::make_shared<tracker::TrackConfidenceModel>(std::move(*m));
  c->source = model;
  return Status::Ok();
}

std::optional<std::string> Digest(const Result<std::string>& sha) {
  if (!sha.ok()) return std::nullopt;
  return *sha;
}

}  // namespace

std::vector<ConfigParam> ConfigParams(CdkfParams* p) {
  auto named = std::make_shared<NamedWeights>();
  tracker::Ab3dmotParams* t = &p->tracker;
  tracker::WaveletParams* w = &p->tracker.wavelet;
  tracker::TrackConfidenceParams* c = &p->confidence;
  const auto learned_name = [t] {
    return t->learned_source.empty() ? std::string("builtin") : t->learned_source;
  };
  const auto confidence_on = [c] { return c->model != nullptr; };
  return {
      // The top level.
      {"", "error_model_sha256",
       DigestField{[p] { return Digest(ErrorModelSha256(p->error_model_source)); }, true}, "",
       "SHA-256 of the error model's file (of the compiled-in one for builtin)", nullptr,
       [p] { return p->error_model != nullptr; }},
      {"", "error_model",
       SourceField{[p] { return p->error_model ? p->error_model_source : std::string("none"); },
                   &named->error_model, "`none`, `builtin` or a path",
                   "must be \"none\", \"builtin\" or a path"},
       "",
       "the detections' localization error model (fusion/error_model.h, "
       "models/error_model.json); the rules that weigh boxes by their errors need it",
       [named, p] { return UseErrorModel(named->error_model, p); }},
      // Before stage 2: late agents' boxes brought to the frame's time.
      {"latency_compensation", "enabled", &p->latency.compensation, "",
       "bring a late agent's boxes (their age: the wire's AgentFrame.age, cdkf track "
       "--agent-delay or --agent-latency) to the frame's time before they are fused: each moved by "
       "the velocity "
       "of its source track (the agent's own boxes over its last captures, matched by distance), "
       "its error grown by its age; off: late boxes are fused where they were captured"},
      {"latency_compensation", "frame_period_s", NumberField{&p->latency.frame_period, 1e-3, 10},
       "s", "time between two frames, which turns a delay in frames into an age"},
      {"latency_compensation", "window", IntegerField{&p->latency.window, 2, 100}, "captures",
       "positions of a source track in its least-squares velocity"},
      {"latency_compensation", "gate_m", NumberField{&p->latency.gate, 0, 100}, "m",
       "a box continues a source track within this ground-plane distance of its prediction"},
      {"latency_compensation", "birth_gate_m", NumberField{&p->latency.birth_gate, 0, 100}, "m",
       "the same for a source track seen once (no velocity yet)"},
      {"latency_compensation", "forget_after_s", NumberField{&p->latency.forget_after, 0, 100}, "s",
       "a source track not continued for this long is dropped"},
      {"latency_compensation", "max_speed_mps", NumberField{&p->latency.max_speed, 0, 1000}, "m/s",
       "a fitted speed above this (relative to the ego) is not used"},
      {"latency_compensation", "sigma_growth_mps", NumberField{&p->latency.sigma_growth, 0, 1000},
       "m/s", "added in quadrature to a late box's x, y, z error sigma per second of its age"},
      {"latency_compensation", "max_age_s", NumberField{&p->latency.max_age, 0, 100}, "s",
       "boxes older than this are dropped when compensation is on; 0: none dropped"},
      {"latency_compensation", "track_motion", &p->latency.track_motion, "",
       "a late box matched to one of the tracker's tracks (the track taken back to the box's "
       "capture time) moves with that track's filtered velocity instead of its source track's"},
      {"latency_compensation", "track_gate_m", NumberField{&p->latency.track_gate, 0, 100}, "m",
       "a late box matches a track within this ground-plane distance of the track at its capture"},
      // Stages 2-3: cross-agent matching and graph-Laplacian refinement.
      {"graph_fusion", "enabled", &p->graph_fusion, "",
       "match boxes across agents and refine their centres on the graph Laplacian"},
      {"graph_fusion", "ciou_threshold", NumberField{&p->cross_agent_ciou_threshold, -2, 1}, "",
       "a cross-agent pair with 3D CIoU at least this is one object"},
      {"graph_fusion", "gating", &p->cross_agent_gating, "",
       "score only the pairs that can pass the threshold (a spatial grid) and match per "
       "connected component instead of one dense Hungarian per agent pair"},
      {"graph_fusion", "min_edge_weight", NumberField{&p->laplacian.min_edge_weight, 0, 0.5}, "",
       "graph edges lighter than this are dropped; 0: fully connected"},
      {"graph_fusion", "edge_scale_m", NumberField{&p->laplacian.edge_scale, -1, 1e4}, "m",
       "scale s of the Gaussian edge weights; at most 0: unit weights"},
      {"graph_fusion", "cross_agent_factor", NumberField{&p->laplacian.cross_agent_factor, 0, 1e3},
       "", "multiplier of the edges between different agents"},
      {"graph_fusion", "anchor_weight", NumberField{&p->laplacian.anchor_weight, 0, 1e6}, "",
       "weight of an anchor row"},
      {"graph_fusion", "anchor_weighting", Choice(&p->anchor_weighting, kAnchorWeightings), "",
       "where a group's anchor lies: its confidence-weighted mean (score, the paper), the "
       "inverse-variance mean or its best-localized box (the last two need an error model)"},
      {"graph_fusion", "consistency_gate", NumberField{&p->consistency_gate, 0, 1e6}, "",
       "two boxes are one object only when the squared Mahalanobis distance of their centres is "
       "at most this (a chi-square quantile, 3 degrees of freedom); 0: off; needs an error model"},
      {"graph_fusion", "disputed_score_factor", NumberField{&p->disputed_score_factor, 0, 1}, "",
       "the score of a representative made only of boxes the gate kept apart is multiplied by "
       "this; 1: no change"},
      {"graph_fusion", "regularization", NumberField{&p->laplacian.regularization, 1e-9, 1e3}, "",
       "weight of every node's data row at its own position"},
      // Stage 4: DBSCAN redundancy reduction.
      {"clustering", "enabled", &p->clustering, "",
       "cluster the refined centres (DBSCAN) and keep one box per cluster"},
      {"clustering", "eps_m", NumberField{&p->dbscan_eps, 0, 100}, "m",
       "neighbourhood radius on the refined (x, y, z)"},
      {"clustering", "min_points", IntegerField{&p->dbscan_min_points, 1, 100}, "",
       "DBSCAN's minimum number of points of a core point's neighbourhood"},
      {"clustering", "representative", Choice(&p->representative, kRepresentativeRules), "",
       "the box a cluster keeps: the most confident (highest_score, the paper), the "
       "best-localized, or the fused centre (the last two need an error model)"},
      {"clustering", "confidence_boost", &p->confidence_boost, "",
       "boost the representative's score (its cluster's highest) to 1 - (1 - cs)^2 when the "
       "cluster holds more than one detection"},
      // Stage 5: tracking.
      {"tracker", "motion", Choice(&t->motion, kMotionModels), "",
       "the tracks' motion model: AB3DMOT's constant-velocity Kalman filter (cv) or the learned "
       "filter (core/filter/learned_kf.h)"},
      {"tracker", "weights",
       SourceField{learned_name, &named->weights, "`builtin`, `builtin-noise` or a path",
                   "must be a non-empty string"},
       "",
       "the learned filter's weights (motion learned); builtin-noise's gain takes the "
       "measurement noise and needs an error model"},
      {"tracker", "weights_sha256",
       DigestField{[learned_name] { return Digest(LearnedKfSha256(learned_name())); }, false}, "",
       "SHA-256 of the learned filter's weights (motion learned only)",
       [named, t] { return UseLearnedWeights(named->weights, t); },
       [t] { return t->motion == tracker::MotionModel::kLearned; }},
      {"tracker", "affinity", Choice(&t->affinity, kAffinities), "",
       "the association's affinity: 3D GIoU (AB3DMOT's) or 3D CIoU"},
      {"tracker", "threshold", NumberField{&t->giou_threshold, -2, 1}, "",
       "minimum affinity of a kept match (GIoU or CIoU)"},
      {"tracker", "gating", &t->gating, "",
       "CIoU only: score just the pairs that can pass the threshold (a spatial grid) and match "
       "per connected component instead of AB3DMOT's dense Hungarian",
       [t] {
         if (t->gating && t->affinity != tracker::Affinity::kCiou3d)
           return KeyError("gating", "spatial gating needs \"affinity\": \"ciou\"");
         return Status::Ok();
       }},
      {"tracker", "min_hits", IntegerField{&t->min_hits, 0, 1000}, "",
       "hits before a track is output (except in the first frames)"},
      {"tracker", "max_age", IntegerField{&t->max_age, 1, 1000}, "frames",
       "frames without an update before a track is deleted"},
      {"tracker", "p0_box", NumberField{&t->p0_box, 1e-9, 1e9}, "m^2, rad^2",
       "initial covariance of the box states"},
      {"tracker", "p0_velocity", NumberField{&t->p0_velocity, 1e-9, 1e9}, "m^2/frame^2",
       "initial covariance of the velocity states"},
      {"tracker", "q_box", NumberField{&t->q_box, 1e-12, 1e9}, "",
       "process noise of the box states"},
      {"tracker", "q_velocity", NumberField{&t->q_velocity, 1e-12, 1e9}, "",
       "process noise of the velocity states"},
      {"tracker", "noise", Choice(&t->per_detection_noise, kNoiseSources), "",
       "the constant-velocity filter's measurement noise: r I (fixed) or each detection's own, "
       "noise_scale diag(sigma^2) of the error model (error_model, which needs the model)"},
      {"tracker", "noise_scale", NumberField{&t->noise_scale, 1e-6, 1e6}, "",
       "the scale of the per-detection measurement noise"},
      {"tracker", "cascade", &p->cascade, "",
       "track-level fusion instead of stages 2-4 (DMSTrack's cascade): each agent's boxes update "
       "the tracks in turn; needs motion cv"},
      {"tracker", "r", NumberField{&t->r, 1e-9, 1e9}, "", "measurement noise (all 7 components)"},
      // Stage 5: wavelet refinement of the track positions.
      {"wavelet", "enabled", &w->enabled, "", "Haar wavelet refinement of the track positions"},
      {"wavelet", "window", IntegerField{&w->window, 4, 1024}, "frames",
       "W_w, positions kept per track"},
      {"wavelet", "levels", IntegerField{&w->levels, 1, 10}, "",
       "Haar decomposition depth (reduced for short windows)"},
      {"wavelet", "alpha", NumberField{&w->alpha, 0, 100}, "",
       "threshold scale in lambda = alpha sigma sqrt(2 log N)"},
      {"wavelet", "feedback", &w->feedback, "",
       "also write the refined position into the filter state"},
      {"wavelet", "detrend", &w->detrend, "",
       "denoise the residual of the window's least-squares line instead of the raw positions"},
      // Stage 6: the track confidence model and the output policy; the section is written only
      // with a model.
      {"confidence", "model",
       SourceField{[c] { return c->model ? c->source : std::string("none"); }, &named->confidence,
                   "`none`, `builtin` or a path", "must be a non-empty string"},
       "",
       "the track confidence model (tracker/track_confidence.h, models/track_confidence.json): "
       "each output's score is its probability of being a true object; none switches the whole "
       "policy off",
       [named, c] {
         // "none" switches off the policy, also a preset's: only a threshold given beside it is
         // kept (and refused without a model).
         if (named->confidence == "none") *c = tracker::TrackConfidenceParams{};
         return Status::Ok();
       },
       confidence_on},
      {"confidence", "model_sha256",
       DigestField{[c] { return Digest(TrackConfidenceSha256(c->source)); }, false}, "",
       "SHA-256 of the track confidence model", nullptr, confidence_on},
      {"confidence", "min_probability", NumberField{&c->min_probability, 0, 1}, "",
       "a track below this probability is not output in that frame (kept tracked); above 0 "
       "needs a model",
       nullptr, confidence_on},
      {"confidence", "hold_until_confirmed", &c->hold_until_confirmed, "",
       "hold a track back only until it first reaches min_probability, then output it in every "
       "frame it is tracked",
       [named, c] { return UseConfidenceModel(named->confidence, c); }, confidence_on},
  };
}

namespace {

std::string Fmt(double d) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", d);
  return buf;
}

std::string Quoted(const std::string& s) { return "`" + s + "`"; }

std::string Interval(const std::string& lo, const std::string& hi) {
  std::string interval = "[";
  interval.append(lo).append(", ").append(hi).append("]");
  return interval;
}

struct Cells {
  std::string type, default_value, range;
};

Cells CellsOf(const ConfigField& field) {
  struct Visitor {
    Cells operator()(bool* b) const { return {"bool", *b ? "`true`" : "`false`", ""}; }
    Cells operator()(const NumberField& f) const {
      return {"number", Quoted(nlohmann::json(*f.value).dump()), Interval(Fmt(f.lo), Fmt(f.hi))};
    }
    Cells operator()(const IntegerField& f) const {
      return {"integer", Quoted(std::to_string(*f.value)),
              Interval(std::to_string(f.lo), std::to_string(f.hi))};
    }
    Cells operator()(const ChoiceField& f) const {
      std::string names;
      for (const std::string& n : f.names) names += (names.empty() ? "" : ", ") + Quoted(n);
      return {"string", Quoted(f.get()), names};
    }
    Cells operator()(const SourceField& f) const { return {"string", Quoted(f.get()), f.values}; }
    Cells operator()(const DigestField&) const { return {"string", "", "SHA-256, hex"}; }
  };
  return std::visit(Visitor{}, field);
}

// The headings of the sections, in the table's order.
struct SectionTitle {
  const char* section;
  const char* title;
};
constexpr SectionTitle kSectionTitles[] = {
    {"", "Top level"},
    {"latency_compensation",
     "`latency_compensation`: late agents' boxes brought to the frame's time (before stage 2)"},
    {"graph_fusion",
     "`graph_fusion`: stages 2-3, cross-agent matching and graph-Laplacian "
     "refinement"},
    {"clustering", "`clustering`: stage 4, DBSCAN redundancy reduction"},
    {"tracker", "`tracker`: stage 5, association and the motion filter"},
    {"wavelet", "`wavelet`: stage 5, wavelet refinement of the track positions"},
    {"confidence", "`confidence`: stage 6, the track confidence model and the output policy"},
};

}  // namespace

std::string ConfigReference() {
  std::string names;
  for (const std::string& n : PresetNames()) names += (names.empty() ? "" : ", ") + Quoted(n);
  std::string md =
      "# Tracker configuration reference\n\n"
      "Generated from the table of dataset/src/config_params.cpp by `cdkf track "
      "--print-config-reference`; a test fails when this file differs from it.\n\n"
      "A configuration (`cdkf track --config FILE`, `cdkf submit --config FILE`) is a JSON "
      "object. Every key is optional: a key left out keeps the value of the preset named by "
      "`\"preset\"` (one of " +
      names +
      ", configs/presets), or the default below without one. `\"description\"` is free text "
      "and is ignored. An unknown key, a value of the wrong type or out of range is an error "
      "naming the file and the key; `--print-config` prints the complete configuration. The "
      "SHA-256 keys are written by `--print-config` and ignored when read.\n";
  CdkfParams defaults;
  const std::vector<ConfigParam> params = ConfigParams(&defaults);
  for (const SectionTitle& s : kSectionTitles) {
    md += "\n## " + std::string(s.title) + "\n\n";
    md += "| key | type | default | range | unit | meaning |\n|---|---|---|---|---|---|\n";
    for (const ConfigParam& p : params) {
      if (std::string(p.section) != s.section) continue;
      const Cells cells = CellsOf(p.field);
      md += "| `" + std::string(p.key) + "` | " + cells.type + " | " + cells.default_value + " | " +
            cells.range + " | " + p.unit + " | " + p.meaning + " |\n";
    }
  }
  return md;
}

}  // namespace cdkf::dataset
