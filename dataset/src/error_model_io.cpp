#include "cdkf/dataset/error_model_io.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/dataset_stats.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/sha256.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::dataset {

extern const std::string& EmbeddedErrorModel();  // presets_generated.cpp

namespace {

using nlohmann::json;
using nlohmann::ordered_json;  // files keep the documented key order

constexpr char kFormat[] = "cdkf-error-model/1";

ordered_json AgentToJson(const AgentErrorModel& m) {
  ordered_json j = {{"samples", m.samples}};
  for (int k = 0; k < kErrorDim; ++k) {
    const SigmaLine& l = m.line[k];
    j[kErrorComponentNames[k]] = {l.a, l.b, l.c};
  }
  return j;
}

Status AgentFromJson(const json& doc, const char* name, const std::string& source,
                     AgentErrorModel* out) {
  auto it = doc.find(name);
  if (it == doc.end() || !it->is_object())
    return Status::InvalidArgument(source + ": " + name + ": missing or not an object");
  const json& j = *it;
  for (auto k = j.begin(); k != j.end(); ++k) {
    const bool known =
        k.key() == "samples" ||
        std::find_if(kErrorComponentNames.begin(), kErrorComponentNames.end(),
                     [&](const char* c) { return k.key() == c; }) != kErrorComponentNames.end();
    if (!known)
      return Status::InvalidArgument(source + ": " + name + "." + k.key() + ": unknown key");
  }
  if (auto s = j.find("samples"); s != j.end()) {
    if (!s->is_number_integer() || s->get<long long>() < 0)
      return Status::InvalidArgument(source + ": " + name + ".samples: must be a count");
    out->samples = static_cast<int>(s->get<long long>());
  }
  for (int k = 0; k < kErrorDim; ++k) {
    const std::string path = source + ": " + name + "." + kErrorComponentNames[k];
    auto c = j.find(kErrorComponentNames[k]);
    if (c == j.end() || !c->is_array() || c->size() != 3)
      return Status::InvalidArgument(
          path + ": must be [a, b, c] (log sigma = a + b range + c (1 - score))");
    double v[3];
    for (int i = 0; i < 3; ++i) {
      if (!(*c)[i].is_number()) return Status::InvalidArgument(path + ": must hold numbers");
      v[i] = (*c)[i].get<double>();
      if (!std::isfinite(v[i]) || std::abs(v[i]) > 1e3)
        return Status::InvalidArgument(path + ": coefficient out of range: " + (*c)[i].dump());
    }
    out->line[k] = SigmaLine{v[0], v[1], v[2]};
  }
  return Status::Ok();
}

// The car seen by `agent` in the frame (its pose for the local truth).
const SimCar* AgentCar(const SimFrame& f, int agent) {
  for (const SimCar& c : f.cars)
    if (c.agent == agent) return &c;
  return nullptr;
}

}  // namespace

std::string ErrorModelToJson(const DetectionErrorModel& model, const std::string& fit) {
  ordered_json doc = {{"format", kFormat},
                      {"ego", AgentToJson(model.ego)},
                      {"cooperative", AgentToJson(model.cooperative)}};
  if (!fit.empty())
    doc["fit"] = ordered_json::parse(fit);  // written by FitErrorModel, not outside input
  return doc.dump(2) + "\n";
}

Result<DetectionErrorModel> ParseErrorModel(const std::string& text, const std::string& source) {
  CDKF_ASSIGN_OR_RETURN(const json doc,
                        ParseFormatDocument(text, source, kFormat, {"ego", "cooperative", "fit"}));
  DetectionErrorModel model;
  CDKF_RETURN_IF_ERROR(AgentFromJson(doc, "ego", source, &model.ego));
  CDKF_RETURN_IF_ERROR(AgentFromJson(doc, "cooperative", source, &model.cooperative));
  return model;
}

Result<DetectionErrorModel> ReadErrorModel(const std::string& path) {
  CDKF_ASSIGN_OR_RETURN(const std::vector<std::string> lines, ReadLines(path));
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  return ParseErrorModel(text, path);
}

Result<std::string> ErrorModelSha256(const std::string& source) {
  if (source == "builtin") return Sha256Hex(EmbeddedErrorModel());
  return FileSha256(source);
}

Result<DetectionErrorModel> BuiltinErrorModel() {
  return ParseErrorModel(EmbeddedErrorModel(), "builtin model (models/error_model.json)");
}

Result<std::vector<ErrorSample>> ErrorSamplesFromDataset(const std::string& dir,
                                                         const std::vector<std::string>& sequences,
                                                         double min_iou) {
  CDKF_ASSIGN_OR_RETURN(const std::vector<std::string> agents, ListAgents(dir + "/detection"));
  if (agents.empty() || agents[0] != "ego")
    return Status::InvalidArgument(dir + "/detection: no 'ego' folder (agent 0)");
  std::vector<ErrorSample> out;
  for (const std::string& name : sequences) {
    CDKF_ASSIGN_OR_RETURN(const auto labels, ReadTrackingFile(dir + "/label/" + name + ".txt",
                                                              TrackingFileKind::kLabels));
    std::map<int, std::vector<Box3D>> truth;  // frame -> ground truth
    for (const auto& o : labels)
      if (o.type != "dontcare") truth[o.frame].push_back(o.box);
    for (size_t a = 0; a < agents.size(); ++a) {
      CDKF_ASSIGN_OR_RETURN(const auto rows,
                            ReadDetections(dir + "/detection/" + agents[a] + "/" + name + ".txt"));
      std::map<int, std::vector<const tracker::Detection*>> dets;
      for (const auto& r : rows) dets[r.frame].push_back(&r.detection);
      for (const auto& [frame, ds] : dets) {
        auto t = truth.find(frame);
        if (t == truth.end()) continue;
        const std::vector<Box3D>& gt = t->second;
        Eigen::MatrixXd cost(ds.size(), gt.size());
        for (size_t i = 0; i < ds.size(); ++i)
          for (size_t j = 0; j < gt.size(); ++j) cost(i, j) = -Iou3d(ds[i]->box, gt[j]);
        for (const Assignment& m : LinearSumAssignment(cost)) {
          if (-cost(m.row, m.col) < min_iou) continue;
          const tracker::Detection& d = *ds[m.row];
          out.push_back(
              {static_cast<int>(a), std::hypot(d.box.x, d.box.z), d.score, d.box, gt[m.col]});
        }
      }
    }
  }
  return out;
}

std::vector<ErrorSample> ErrorSamplesFromSimulation(const std::vector<SimSequence>& sequences,
                                                    double sensor_height, bool local) {
  std::vector<ErrorSample> out;
  for (const SimSequence& seq : sequences) {
    for (const SimFrame& f : seq.frames) {
      std::map<int, const SimCar*> car;
      for (const SimCar& c : f.cars) car[c.id] = &c;
      std::map<int, const Box3D*> label;
      for (const SimLabel& l : f.labels) label[l.id] = &l.box;
      const auto& per_agent = local ? f.detections_local : f.detections_ego;
      for (size_t a = 0; a < per_agent.size(); ++a) {
        const SimCar* sensor = AgentCar(f, static_cast<int>(a));
        for (const SimDetection& d : per_agent[a]) {
          if (d.gt_id < 0) continue;
          Box3D truth;
          if (local) {
            if (!sensor || !car.count(d.gt_id)) continue;
            truth = CarBoxInSensor(*car[d.gt_id], Rigid2{sensor->x, sensor->y, sensor->yaw},
                                   sensor_height);
          } else {
            auto l = label.find(d.gt_id);
            if (l == label.end()) continue;
            truth = *l->second;
          }
          out.push_back({static_cast<int>(a), d.range, d.score, d.box, truth});
        }
      }
    }
  }
  return out;
}

}  // namespace cdkf::dataset
