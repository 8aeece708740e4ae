#include "row_json.h"

#include <cmath>
#include <vector>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/protocol/messages.h"
#include "json_fields.h"
#include "message_fields.h"

namespace cdkf::protocol {

using nlohmann::json;

namespace {

// A run's stored agents record as JSON: what the server stored ("[]" before it recorded them);
// an array whatever the store holds.
json StoredAgents(const std::string& agents_json) {
  json a = dataset::ParseJsonOrDiscarded(agents_json);
  return a.is_array() ? a : json::array();
}

// The n numbers of a JSON array `j` from index `from` (its last ones) into out[0..n); false when
// it is not such an array.
bool ReadNumbers(const json& j, size_t from, size_t n, double* out) {
  if (!j.is_array() || j.size() != from + n) return false;
  for (size_t i = 0; i < n; ++i) {
    if (!j[from + i].is_number()) return false;
    out[i] = j[from + i].get<double>();
  }
  return true;
}

}  // namespace

json RunToJson(const storage::RunRow& r) {
  FieldWriter w;
  const std::string status(storage::RunStatusName(r.status));
  VisitFields(r, status, w);
  w.body()["agents"] = StoredAgents(r.info.agents_json);
  return w.body();
}

Status RunFromJson(const json& j, const std::string& what, storage::RunRow* r) {
  FieldReader f(&j, what, ReplyError);
  std::string status = "running";
  VisitFields(*r, status, f);
  CDKF_RETURN_IF_ERROR(f.status());
  if (const auto a = j.find("agents"); a != j.end()) {  // absent from earlier servers' replies
    Result<std::vector<AgentSource>> agents = AgentsFromJson(*a, what + ": agents");
    if (!agents.ok()) return ReplyError(agents.status().message());
    r->info.agents_json = AgentsToJson(*agents).dump();
  }
  Result<storage::RunStatus> s = storage::ParseRunStatus(status);
  if (!s.ok()) return ReplyError(what + ": status: " + s.status().message());
  r->status = *s;
  return Status::Ok();
}

json TrackToJson(const storage::TrackRow& t) {
  FieldWriter w;
  VisitFields(t, w);
  return w.body();
}

Status TrackFromJson(const json& j, const std::string& what, storage::TrackRow* t) {
  FieldReader f(&j, what, ReplyError);
  VisitFields(*t, f);
  return f.status();
}

json FrameInputToJson(const storage::FrameInput& f) {
  json agents = json::array();
  for (const tracker::AgentFrame& a : f.agents) {
    json boxes = json::array();
    for (const tracker::Detection& d : a.detections) {
      boxes.push_back({d.box.x, d.box.y, d.box.z, d.box.l, d.box.w, d.box.h, d.box.yaw, d.score,
                       d.type, d.alpha, d.x1, d.y1, d.x2, d.y2});
    }
    json agent = {{"pose", {a.ego_T_agent.tx, a.ego_T_agent.tz, a.ego_T_agent.yaw}},
                  {"boxes", boxes}};
    if (a.age != 0) agent["age"] = a.age;  // [s] a late agent's
    agents.push_back(std::move(agent));
  }
  json gt = nullptr;
  if (f.has_ground_truth) {
    gt = json::array();
    for (const eval::TrackingObject& o : f.ground_truth) {
      gt.push_back({o.track_id, o.type, o.truncation, o.occlusion, o.alpha, o.x1, o.y1, o.x2, o.y2,
                    o.box.x, o.box.y, o.box.z, o.box.l, o.box.w, o.box.h, o.box.yaw, o.score});
    }
  }
  return {{"frame", f.frame}, {"timestamp", f.timestamp}, {"agents", agents}, {"ground_truth", gt}};
}

Status FrameInputFromJson(const json& j, const std::string& what, const std::string& sequence,
                          storage::FrameInput* f) {
  FieldReader fields(&j, what, ReplyError);
  fields.Read("frame", &f->frame);
  fields.Read("timestamp", &f->timestamp);
  CDKF_RETURN_IF_ERROR(fields.status());
  f->sequence = sequence;
  if (!j.contains("agents") || !j["agents"].is_array()) {
    return ReplyError(what + ": agents: expected an array");
  }
  for (size_t a = 0; a < j["agents"].size(); ++a) {
    const json& agent = j["agents"][a];
    const std::string at = what + ": agents[" + std::to_string(a) + "]";
    tracker::AgentFrame af;
    double pose[3];
    if (!agent.is_object() || !agent.contains("pose") || !ReadNumbers(agent["pose"], 0, 3, pose)) {
      return ReplyError(at + ": pose: expected [tx, tz, yaw]");
    }
    af.ego_T_agent = {pose[0], pose[1], pose[2]};
    if (agent.contains("age")) {
      if (!agent["age"].is_number()) return ReplyError(at + ": age: expected a number");
      af.age = agent["age"].get<double>();
    }
    if (!agent.contains("boxes") || !agent["boxes"].is_array()) {
      return ReplyError(at + ": boxes: expected an array");
    }
    for (size_t b = 0; b < agent["boxes"].size(); ++b) {
      double v[14];
      if (!ReadNumbers(agent["boxes"][b], 0, 14, v)) {
        return ReplyError(at + ": boxes[" + std::to_string(b) + "]: expected 14 numbers");
      }
      if (!(std::abs(v[8]) <= 1e6) || v[8] != std::floor(v[8])) {
        return ReplyError(at + ": boxes[" + std::to_string(b) + "]: type: expected an integer");
      }
      tracker::Detection d;
      d.box = Box3D{v[0], v[1], v[2], v[3], v[4], v[5], v[6]};
      d.score = v[7];
      d.type = static_cast<int>(v[8]);
      d.alpha = v[9];
      d.x1 = v[10], d.y1 = v[11], d.x2 = v[12], d.y2 = v[13];
      af.detections.push_back(d);
    }
    f->agents.push_back(std::move(af));
  }
  const json& gt = j.contains("ground_truth") ? j["ground_truth"] : json(nullptr);
  f->has_ground_truth = !gt.is_null();
  if (f->has_ground_truth && !gt.is_array()) {
    return ReplyError(what + ": ground_truth: expected an array or null");
  }
  for (size_t k = 0; f->has_ground_truth && k < gt.size(); ++k) {
    const json& o = gt[k];
    double v[15];
    if (!o.is_array() || o.size() != 17 || !o[0].is_number_integer() || !o[1].is_string() ||
        !o[2].is_number_integer() || !o[3].is_number_integer() || !ReadNumbers(o, 2, 15, v)) {
      return ReplyError(what + ": ground_truth[" + std::to_string(k) +
                        "]: expected [id, type, truncation, occlusion, 13 numbers]");
    }
    eval::TrackingObject t;
    t.frame = f->frame;
    t.track_id = o[0].get<int>();
    t.type = o[1].get<std::string>();
    t.truncation = o[2].get<int>();
    t.occlusion = o[3].get<int>();
    t.alpha = v[2];
    t.x1 = v[3], t.y1 = v[4], t.x2 = v[5], t.y2 = v[6];
    t.box = Box3D{v[7], v[8], v[9], v[10], v[11], v[12], v[13]};
    t.score = v[14];
    f->ground_truth.push_back(std::move(t));
  }
  return Status::Ok();
}

}  // namespace cdkf::protocol
