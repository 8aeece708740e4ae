#include "cdkf/dataset/track_confidence_io.h"

#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/dataset_stats.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/sha256.h"
#include "cdkf/dataset/text_fields.h"

namespace cdkf::dataset {

extern const std::string& EmbeddedTrackConfidence();  // presets_generated.cpp

namespace {

using nlohmann::json;
using nlohmann::ordered_json;  // files keep the documented key order
using tracker::ConfidenceVec;
using tracker::kConfidenceDim;
using tracker::kConfidenceInputNames;

constexpr char kFormat[] = "cdkf-track-confidence/1";
// Coefficients beyond this are no model of this world (and would overflow the logit).
constexpr double kMaxCoefficient = 1e6;

ordered_json VecToJson(const ConfidenceVec& v) {
  ordered_json a = ordered_json::array();
  for (int k = 0; k < kConfidenceDim; ++k) a.push_back(v[k]);
  return a;
}

Status Coefficient(const json& v, const std::string& where, double* out) {
  if (!v.is_number()) return Status::InvalidArgument(where + ": must be a number, got " + v.dump());
  const double d = v.get<double>();
  if (!std::isfinite(d) || std::abs(d) > kMaxCoefficient)
    return Status::InvalidArgument(where + ": out of range: " + v.dump());
  *out = d;
  return Status::Ok();
}

Status VecFromJson(const json& doc, const char* key, const std::string& source,
                   ConfidenceVec* out) {
  const std::string where = source + ": " + key;
  auto it = doc.find(key);
  if (it == doc.end()) return Status::InvalidArgument(where + ": missing");
  if (!it->is_array() || it->size() != static_cast<size_t>(kConfidenceDim))
    return Status::InvalidArgument(where + ": must be an array of " +
                                   std::to_string(kConfidenceDim) + " numbers (one per input)");
  for (int k = 0; k < kConfidenceDim; ++k) {
    CDKF_RETURN_IF_ERROR(Coefficient(
        (*it)[static_cast<size_t>(k)],
        where + "[" + std::to_string(k) + "] (" + kConfidenceInputNames[k] + ")", &(*out)[k]));
  }
  return Status::Ok();
}

// The truth boxes of one sequence: frame -> class name (lower case) -> boxes.
using TruthByFrame = std::map<int, std::map<std::string, std::vector<Box3D>>>;

}  // namespace

std::string TrackConfidenceToJson(const tracker::TrackConfidenceModel& model,
                                  const std::string& fit) {
  ordered_json inputs = ordered_json::array();
  for (const char* name : kConfidenceInputNames) inputs.push_back(name);
  ordered_json doc = {{"format", kFormat},
                      {"inputs", inputs},
                      {"mean", VecToJson(model.mean)},
                      {"scale", VecToJson(model.scale)},
                      {"weight", VecToJson(model.weight)},
                      {"bias", model.bias}};
  if (!fit.empty()) doc["fit"] = ordered_json::parse(fit);  // written by the fit, not outside input
  return doc.dump(2) + "\n";
}

Result<tracker::TrackConfidenceModel> ParseTrackConfidence(const std::string& text,
                                                           const std::string& source) {
  CDKF_ASSIGN_OR_RETURN(const json doc,
                        ParseFormatDocument(text, source, kFormat,
                                            {"inputs", "mean", "scale", "weight", "bias", "fit"}));
  auto inputs = doc.find("inputs");
  std::string expected;
  for (const char* name : kConfidenceInputNames)
    expected += (expected.empty() ? "" : ", ") + std::string(name);
  bool inputs_ok = inputs != doc.end() && inputs->is_array() &&
                   inputs->size() == static_cast<size_t>(kConfidenceDim);
  for (int k = 0; inputs_ok && k < kConfidenceDim; ++k) {
    const json& name = (*inputs)[static_cast<size_t>(k)];
    inputs_ok = name.is_string() && name.get<std::string>() == kConfidenceInputNames[k];
  }
  if (!inputs_ok)
    return Status::InvalidArgument(source + ": inputs: must be [" + expected + "] in this order");
  tracker::TrackConfidenceModel model;
  CDKF_RETURN_IF_ERROR(VecFromJson(doc, "mean", source, &model.mean));
  CDKF_RETURN_IF_ERROR(VecFromJson(doc, "scale", source, &model.scale));
  for (int k = 0; k < kConfidenceDim; ++k) {
    if (!(model.scale[k] > 0)) {
      return Status::InvalidArgument(source + ": scale[" + std::to_string(k) + "] (" +
                                     kConfidenceInputNames[k] + "): must be > 0");
    }
  }
  CDKF_RETURN_IF_ERROR(VecFromJson(doc, "weight", source, &model.weight));
  auto b = doc.find("bias");
  if (b == doc.end()) return Status::InvalidArgument(source + ": bias: missing");
  CDKF_RETURN_IF_ERROR(Coefficient(*b, source + ": bias", &model.bias));
  if (auto fit = doc.find("fit"); fit != doc.end() && !fit->is_object())
    return Status::InvalidArgument(source + ": fit: must be an object");
  return model;
}

Result<tracker::TrackConfidenceModel> ReadTrackConfidence(const std::string& path) {
  CDKF_ASSIGN_OR_RETURN(const std::vector<std::string> lines, ReadLines(path));
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  return ParseTrackConfidence(text, path);
}

Result<tracker::TrackConfidenceModel> BuiltinTrackConfidence() {
  if (EmbeddedTrackConfidence().empty())
    return Status::NotFound(
        "builtin track confidence model: the build found no models/track_confidence.json");
  return ParseTrackConfidence(EmbeddedTrackConfidence(),
                              "builtin model (models/track_confidence.json)");
}

Result<std::string> TrackConfidenceSha256(const std::string& source) {
  if (source == "builtin") return Sha256Hex(EmbeddedTrackConfidence());
  return FileSha256(source);
}

Result<std::vector<tracker::ConfidenceSample>> ConfidenceSamplesFromDataset(
    const std::string& dir, const std::vector<std::string>& sequences,
    const tracker::CdkfParams& params, double min_iou,
    const std::function<void(int frames)>& progress) {
  CDKF_ASSIGN_OR_RETURN(const std::vector<std::string> agents, ListAgents(dir + "/detection"));
  if (agents.empty() || agents[0] != "ego")
    return Status::InvalidArgument(dir + "/detection: no 'ego' folder (agent 0)");
  std::vector<std::string> agent_dirs;
  for (const std::string& a : agents) agent_dirs.push_back(dir + "/detection/" + a);
  CDKF_ASSIGN_OR_RETURN(const std::vector<SeqmapEntry> seqmap, ReadSeqmap(dir + "/seqmap.txt"));
  std::map<std::string, const SeqmapEntry*> by_name;
  for (const SeqmapEntry& e : seqmap) by_name[e.name] = &e;
  std::vector<tracker::ConfidenceSample> out;
  int next_id = 1;
  for (const std::string& name : sequences) {
    auto entry = by_name.find(name);
    if (entry == by_name.end())
      return Status::InvalidArgument(dir + "/seqmap.txt: no sequence " + name);
    const SeqmapEntry& e = *entry->second;
    CDKF_ASSIGN_OR_RETURN(const auto labels, ReadTrackingFile(dir + "/label/" + name + ".txt",
                                                              TrackingFileKind::kLabels));
    TruthByFrame truth;
    for (const auto& o : labels)
      if (o.type != "dontcare") truth[o.frame][o.type].push_back(o.box);
    CDKF_ASSIGN_OR_RETURN(const tracker::AgentFrames frames, ReadAgentFrames(agent_dirs, e));
    const auto outputs = tracker::TrackSequence(params, frames, &next_id);
    const std::vector<Box3D> none;
    std::vector<tracker::TrackOutput> of_class;
    for (size_t f = 0; f < outputs.size(); ++f) {
      const int frame = e.first + static_cast<int>(f);
      const auto frame_truth = truth.find(frame);
      // Each class's tracks against that class's truth.
      std::map<std::string, std::vector<size_t>> classes;
      for (size_t i = 0; i < outputs[f].size(); ++i) {
        std::string type = TypeName(outputs[f][i].info.type);  // as labels are read: lower case
        for (char& c : type) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        classes[type].push_back(i);
      }
      for (const auto& [type, members] : classes) {
        const std::vector<Box3D>* gt = &none;
        if (frame_truth != truth.end()) {
          auto t = frame_truth->second.find(type);
          if (t != frame_truth->second.end()) gt = &t->second;
        }
        of_class.clear();
        for (size_t i : members) of_class.push_back(outputs[f][i]);
        const std::vector<bool> matched = tracker::MatchTracksToTruth(of_class, *gt, min_iou);
        for (size_t k = 0; k < of_class.size(); ++k)
          out.push_back({tracker::FeaturesOf(of_class[k]), matched[k]});
      }
    }
    if (progress) progress(e.num_frames());
  }
  return out;
}

}  // namespace cdkf::dataset
