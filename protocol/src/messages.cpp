#include "cdkf/protocol/messages.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/eval_json.h"

namespace cdkf::protocol {

namespace {

using nlohmann::json;

const char* TypeName(const json& v) { return v.type_name(); }

// Reads the fields of one JSON object body, each with its default when absent. The first type
// error is kept (naming the message and the field) and every later read is a no-op, so a decoder
// reads all its fields and checks status() once. `make_error` is InvalidArgument for requests
// (the client sent it) and Corruption for replies (the server did).
class Fields {
 public:
  using MakeError = Status (*)(std::string);
  Fields(std::string_view body, std::string what, MakeError make_error)
      : what_(std::move(what)), make_error_(make_error) {
    if (body.empty()) return;  // no body: every field at its default
    if (Status bounds = dataset::CheckJsonBounds(body, what_ + ": the body"); !bounds.ok()) {
      status_ = make_error_(bounds.message());
      return;
    }
    owned_ = json::parse(body, nullptr, false);
    if (owned_.is_discarded()) {
      status_ = make_error_(what_ + ": the body is not valid JSON");
    } else if (!owned_.is_object()) {
      status_ = make_error_(what_ + ": the body is " + TypeName(owned_) + ", not an object");
    }
  }
  // An element of a document already parsed.
  Fields(const json* doc, std::string what, MakeError make_error)
      : what_(std::move(what)), make_error_(make_error), doc_(doc) {
    if (!doc->is_object()) status_ = make_error_(what_ + ": " + TypeName(*doc) + ", not an object");
  }

  const json& doc() const { return *doc_; }
  const Status& status() const { return status_; }
  void Fail(const std::string& field, const std::string& why) {
    if (status_.ok()) status_ = make_error_(what_ + ": " + field + ": " + why);
  }

  void Read(const char* key, std::string* out) {
    if (const json* v = Get(key)) {
      if (v->is_string()) {
        *out = v->get<std::string>();
      } else {
        Wrong(key, "a string", *v);
      }
    }
  }
  void Read(const char* key, double* out) {
    if (const json* v = Get(key)) {
      if (v->is_number()) {
        *out = v->get<double>();
      } else {
        Wrong(key, "a number", *v);
      }
    }
  }
  void Read(const char* key, int64_t* out) {
    if (const json* v = Get(key)) {
      if (v->is_number_integer()) {
        *out = v->get<int64_t>();
      } else {
        Wrong(key, "an integer", *v);
      }
    }
  }
  void Read(const char* key, int* out) {
    int64_t wide = *out;
    Read(key, &wide);
    if (wide < INT32_MIN || wide > INT32_MAX) {
      Fail(key, std::to_string(wide) + " is out of range");
      return;
    }
    *out = static_cast<int>(wide);
  }
  // An object of strings (tags).
  void Read(const char* key, std::map<std::string, std::string>* out) {
    if (const json* v = Get(key)) {
      if (!v->is_object()) return Wrong(key, "an object of strings", *v);
      for (const auto& [k, value] : v->items()) {
        if (!value.is_string()) return Fail(std::string(key) + "." + k, "expected a string");
        (*out)[k] = value.get<std::string>();
      }
    }
  }
  // An array of strings.
  void Read(const char* key, std::vector<std::string>* out) {
    if (const json* v = Get(key)) {
      if (!v->is_array()) return Wrong(key, "an array of strings", *v);
      for (const json& e : *v) {
        if (!e.is_string()) return Wrong(key, "an array of strings", *v);
        out->push_back(e.get<std::string>());
      }
    }
  }
  // A string that may be absent (nullopt) or null.
  void Read(const char* key, std::optional<std::string>* out) {
    if (const json* v = Get(key)) {
      if (v->is_null()) return;
      if (!v->is_string()) return Wrong(key, "a string", *v);
      *out = v->get<std::string>();
    }
  }
  bool Has(const char* key) const { return Get(key) != nullptr; }
  void Read(const char* key, bool* out) {
    if (const json* v = Get(key)) {
      if (v->is_boolean()) {
        *out = v->get<bool>();
      } else {
        Wrong(key, "true or false", *v);
      }
    }
  }
  // A JSON value kept as its text: a string as is, an object as its dump (null and absent: "").
  void ReadDocument(const char* key, std::string* out) {
    if (const json* v = Get(key)) {
      if (v->is_string()) {
        *out = v->get<std::string>();
      } else if (v->is_object()) {
        *out = v->dump();
      } else if (!v->is_null()) {
        Wrong(key, "a JSON object or its text", *v);
      }
    }
  }

 private:
  const json* Get(const char* key) const {
    if (!status_.ok() || !doc_->is_object()) return nullptr;
    auto it = doc_->find(key);
    return it == doc_->end() ? nullptr : &*it;
  }
  void Wrong(const char* key, const char* expected, const json& got) {
    Fail(key, std::string("expected ") + expected + ", got " + TypeName(got));
  }

  std::string what_;
  MakeError make_error_;
  json owned_;                 // a parsed body
  const json* doc_ = &owned_;  // what is read: owned_ or an element of another document
  Status status_;
};

Status RequestError(std::string m) { return Status::InvalidArgument(std::move(m)); }
Status ReplyError(std::string m) { return Status::Corruption(std::move(m)); }

template <typename T>
std::string RequestWhat() {
  return std::string(T::kName) + " request";
}
template <typename T>
std::string ReplyWhat() {
  return std::string(T::kName) + " reply";
}

transport::Request Envelope(RequestKind kind, int64_t run, const json& body) {
  transport::Request r;
  r.kind = static_cast<int32_t>(kind);
  r.run_id = run;
  if (!body.is_null()) r.body = body.dump();
  return r;
}

}  // namespace

json AgentsToJson(const std::vector<AgentSource>& agents) {
  json a = json::array();
  for (const AgentSource& s : agents) {
    a.push_back({{"name", s.name}, {"folder", s.folder}, {"absolute", s.absolute}});
  }
  return a;
}

Result<std::vector<AgentSource>> AgentsFromJson(const json& j, const std::string& what) {
  if (!j.is_array()) return Status::InvalidArgument(what + ": must be an array of agents");
  if (j.size() > kMaxAgentSources) {
    return Status::InvalidArgument(what + ": " + std::to_string(j.size()) + " agents, at most " +
                                   std::to_string(kMaxAgentSources));
  }
  std::vector<AgentSource> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string at = what + "[" + std::to_string(i) + "]";
    if (!j[i].is_object()) return Status::InvalidArgument(at + ": must be an object");
    AgentSource s;
    for (auto [key, field] : {std::pair<const char*, std::string*>{"name", &s.name},
                              {"folder", &s.folder},
                              {"absolute", &s.absolute}}) {
      const auto it = j[i].find(key);
      if (it == j[i].end() || !it->is_string()) {
        return Status::InvalidArgument(at + "." + key + ": must be a string");
      }
      *field = it->get<std::string>();
      if (field->size() > kMaxAgentSourceBytes) {
        return Status::InvalidArgument(at + "." + key + ": longer than " +
                                       std::to_string(kMaxAgentSourceBytes) + " bytes");
      }
      for (const char c : *field) {
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          return Status::InvalidArgument(at + "." + key + ": has a control character");
        }
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

namespace {

// A run's stored agents record as JSON: what the server stored ("[]" before it recorded them);
// an array whatever the store holds.
json StoredAgents(const std::string& agents_json) {
  json a = dataset::ParseJsonOrDiscarded(agents_json);
  return a.is_array() ? a : json::array();
}

json RunToJson(const storage::RunRow& r) {
  return {{"id", r.id},
          {"name", r.info.name},
          {"preset", r.info.preset},
          {"dataset", r.info.dataset},
          {"protocol", r.info.protocol},
          {"iou", r.info.iou},
          {"status", std::string(storage::RunStatusName(r.status))},
          {"created", r.created},
          {"finished", r.finished},
          {"frames", r.frames},
          {"software_version", r.info.software_version},
          {"client_version", r.info.client_version},
          {"source_commit", r.info.source_commit},
          {"tags", r.info.tags},
          {"note", r.info.note},
          {"agents", StoredAgents(r.info.agents_json)}};
}

Status RunFromJson(const json& j, const std::string& what, storage::RunRow* r) {
  Fields f(&j, what, ReplyError);
  std::string status = "running";
  f.Read("id", &r->id);
  f.Read("name", &r->info.name);
  f.Read("preset", &r->info.preset);
  f.Read("dataset", &r->info.dataset);
  f.Read("protocol", &r->info.protocol);
  f.Read("iou", &r->info.iou);
  f.Read("status", &status);
  f.Read("created", &r->created);
  f.Read("finished", &r->finished);
  f.Read("frames", &r->frames);
  f.Read("software_version", &r->info.software_version);
  f.Read("client_version", &r->info.client_version);
  f.Read("source_commit", &r->info.source_commit);
  f.Read("tags", &r->info.tags);
  f.Read("note", &r->info.note);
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

// The reply bodies that are a JSON array of objects.
template <typename Item, typename ReadItem>
Status ReadArray(std::string_view body, const std::string& what, std::vector<Item>* out,
                 ReadItem read) {
  const json doc = dataset::ParseJsonOrDiscarded(body);
  if (doc.is_discarded() || !doc.is_array()) return ReplyError(what + ": not a JSON array");
  out->reserve(doc.size());
  for (size_t i = 0; i < doc.size(); ++i) {
    Item item;
    CDKF_RETURN_IF_ERROR(read(doc[i], what + "[" + std::to_string(i) + "]", &item));
    out->push_back(std::move(item));
  }
  return Status::Ok();
}

}  // namespace

int32_t ReplyCodeOf(const Status& s) {
  switch (s.code()) {
    case Status::Code::kOk:
      return kOk;
    case Status::Code::kInvalidArgument:
      return kBadRequest;
    case Status::Code::kNotFound:
      return kNotFound;
    default:
      return kInternal;
  }
}

Status StatusOfReply(const transport::Reply& reply) {
  switch (reply.code) {
    case kOk:
      return Status::Ok();
    case kBadRequest:
      return Status::InvalidArgument(reply.message);
    case kNotFound:
      return Status::NotFound(reply.message);
    default:
      return Status::Internal(reply.message);
  }
}

// ---- Requests ------------------------------------------------------------------------------

transport::Request EncodeRequest(const BeginRunRequest& r) {
  json body = {{"name", r.name},
               {"preset", r.preset},
               {"dataset", r.dataset},
               {"protocol", r.protocol},
               {"iou", r.iou}};
  if (!r.config.empty()) body["config"] = r.config;
  // The history metadata only when there is some, so that a body without it is version 1's.
  if (!r.tags.empty()) body["tags"] = r.tags;
  if (!r.note.empty()) body["note"] = r.note;
  if (!r.client_version.empty()) body["client_version"] = r.client_version;
  if (!r.source_commit.empty()) body["source_commit"] = r.source_commit;
  if (!r.request_key.empty()) body["request_key"] = r.request_key;
  if (!r.agents.empty()) body["agents"] = AgentsToJson(r.agents);
  return Envelope(r.kKind, 0, body);
}
// The credential travels only when there is one, so that a body without it is version 1's.
json WithCredential(json body, const std::string& credential) {
  if (!credential.empty()) {
    if (body.is_null()) body = json::object();
    body["credential"] = credential;
  }
  return body;
}

transport::Request EncodeRequest(const EndRunRequest& r) {
  return Envelope(r.kKind, r.run_id, WithCredential(nullptr, r.credential));
}
transport::Request EncodeRequest(const AbortRequest& r) {
  return Envelope(r.kKind, r.run_id, WithCredential(json{{"reason", r.reason}}, r.credential));
}
transport::Request EncodeRequest(const QueryRunsRequest& r) {
  json body = {{"name", r.name}, {"preset", r.preset}, {"status", r.status}};
  if (r.listing) {
    body.update({{"listing", true},
                 {"since", r.since},
                 {"dataset", r.dataset},
                 {"tags", r.tags},
                 {"where", r.where},
                 {"sort", r.sort},
                 {"limit", r.limit},
                 {"offset", r.offset}});
    if (!r.columns.empty()) body["columns"] = r.columns;
  }
  return Envelope(r.kKind, 0, body);
}
transport::Request EncodeRequest(const UpdateRunRequest& r) {
  json body = {{"set_tags", r.set_tags}, {"remove_tags", r.remove_tags}};
  if (r.note) body["note"] = *r.note;
  return Envelope(r.kKind, r.run_id, WithCredential(body, r.credential));
}
transport::Request EncodeRequest(const DeleteRunRequest& r) {
  return Envelope(r.kKind, r.run_id, WithCredential(nullptr, r.credential));
}
transport::Request EncodeRequest(const SummaryRequest& r) {
  return Envelope(r.kKind, r.run_id, nullptr);
}
transport::Request EncodeRequest(const StatusRequest& r) { return Envelope(r.kKind, 0, nullptr); }
transport::Request EncodeRequest(const TracksRequest& r) {
  return Envelope(r.kKind, r.run_id, json{{"sequence", r.sequence}, {"frame", r.frame}});
}
transport::Request EncodeRequest(const InputsRequest& r) {
  return Envelope(r.kKind, r.run_id,
                  json{{"sequence", r.sequence}, {"first", r.first}, {"max_frames", r.max_frames}});
}
transport::Request EncodeRequest(const ResumeRequest& r) {
  return Envelope(r.kKind, r.run_id, WithCredential(nullptr, r.credential));
}

void AddressTo(const std::string& server, transport::Request* request) {
  json body = request->body.empty() ? json::object() : dataset::ParseJsonOrDiscarded(request->body);
  if (!body.is_object()) return;  // not ours to repair: the server names the bad body
  body["server"] = server;
  request->body = body.dump();
}

std::string AddresseeOf(const transport::Request& request) {
  // Cheap for the many requests that name no server (a client of one server, a batch's EndRun).
  if (request.body.find("\"server\"") == std::string::npos) return "";
  const json body = dataset::ParseJsonOrDiscarded(request.body);
  if (!body.is_object()) return "";
  auto it = body.find("server");
  return it != body.end() && it->is_string() ? it->get<std::string>() : "";
}

template <>
Result<BeginRunRequest> DecodeRequest(const transport::Request& req) {
  BeginRunRequest r;
  Fields f(req.body, RequestWhat<BeginRunRequest>(), RequestError);
  f.Read("name", &r.name);
  f.Read("preset", &r.preset);
  f.ReadDocument("config", &r.config);
  f.Read("dataset", &r.dataset);
  f.Read("protocol", &r.protocol);
  f.Read("iou", &r.iou);
  f.Read("tags", &r.tags);
  f.Read("note", &r.note);
  f.Read("client_version", &r.client_version);
  f.Read("source_commit", &r.source_commit);
  f.Read("request_key", &r.request_key);
  CDKF_RETURN_IF_ERROR(f.status());
  if (!req.body.empty()) {  // an empty body is every field at its default
    if (const auto a = f.doc().find("agents"); a != f.doc().end()) {
      CDKF_ASSIGN_OR_RETURN(r.agents,
                            AgentsFromJson(*a, RequestWhat<BeginRunRequest>() + ": agents"));
    }
  }
  return r;
}
// The requests that name a run and may carry its credential, and nothing else.
template <typename T>
Result<T> DecodeRunAndCredential(const transport::Request& req) {
  T r;
  r.run_id = req.run_id;
  Fields f(req.body, RequestWhat<T>(), RequestError);
  f.Read("credential", &r.credential);
  CDKF_RETURN_IF_ERROR(f.status());
  return r;
}
template <>
Result<EndRunRequest> DecodeRequest(const transport::Request& req) {
  return DecodeRunAndCredential<EndRunRequest>(req);
}
template <>
Result<AbortRequest> DecodeRequest(const transport::Request& req) {
  AbortRequest r;
  r.run_id = req.run_id;
  Fields f(req.body, RequestWhat<AbortRequest>(), RequestError);
  f.Read("reason", &r.reason);
  f.Read("credential", &r.credential);
  CDKF_RETURN_IF_ERROR(f.status());
  return r;
}
template <>
Result<QueryRunsRequest> DecodeRequest(const transport::Request& req) {
  QueryRunsRequest r;
  Fields f(req.body, RequestWhat<QueryRunsRequest>(), RequestError);
  f.Read("name", &r.name);
  f.Read("preset", &r.preset);
  f.Read("status", &r.status);
  f.Read("listing", &r.listing);
  f.Read("since", &r.since);
  f.Read("dataset", &r.dataset);
  f.Read("tags", &r.tags);
  f.Read("where", &r.where);
  f.Read("sort", &r.sort);
  f.Read("limit", &r.limit);
  f.Read("offset", &r.offset);
  f.Read("columns", &r.columns);
  CDKF_RETURN_IF_ERROR(f.status());
  if (r.limit < 0 || r.offset < 0) {
    return RequestError(RequestWhat<QueryRunsRequest>() + ": limit and offset must not be negative");
  }
  return r;
}
template <>
Result<UpdateRunRequest> DecodeRequest(const transport::Request& req) {
  UpdateRunRequest r;
  r.run_id = req.run_id;
  Fields f(req.body, RequestWhat<UpdateRunRequest>(), RequestError);
  f.Read("set_tags", &r.set_tags);
  f.Read("remove_tags", &r.remove_tags);
  f.Read("note", &r.note);
  f.Read("credential", &r.credential);
  CDKF_RETURN_IF_ERROR(f.status());
  return r;
}
template <>
Result<DeleteRunRequest> DecodeRequest(const transport::Request& req) {
  return DecodeRunAndCredential<DeleteRunRequest>(req);
}
template <>
Result<SummaryRequest> DecodeRequest(const transport::Request& req) {
  return SummaryRequest{req.run_id};
}
template <>
Result<StatusRequest> DecodeRequest(const transport::Request&) {
  return StatusRequest{};
}
template <>
Result<TracksRequest> DecodeRequest(const transport::Request& req) {
  TracksRequest r;
  r.run_id = req.run_id;
  Fields f(req.body, RequestWhat<TracksRequest>(), RequestError);
  f.Read("sequence", &r.sequence);
  f.Read("frame", &r.frame);
  CDKF_RETURN_IF_ERROR(f.status());
  return r;
}
template <>
Result<InputsRequest> DecodeRequest(const transport::Request& req) {
  InputsRequest r;
  r.run_id = req.run_id;
  Fields f(req.body, RequestWhat<InputsRequest>(), RequestError);
  f.Read("sequence", &r.sequence);
  f.Read("first", &r.first);
  f.Read("max_frames", &r.max_frames);
  CDKF_RETURN_IF_ERROR(f.status());
  if (r.max_frames < 1) {
    return RequestError(RequestWhat<InputsRequest>() + ": max_frames: expected at least 1, got " +
                        std::to_string(r.max_frames));
  }
  return r;
}
template <>
Result<ResumeRequest> DecodeRequest(const transport::Request& req) {
  return DecodeRunAndCredential<ResumeRequest>(req);
}

// ---- Replies -------------------------------------------------------------------------------

void EncodeReply(const BeginRunReply& r, transport::Reply* reply) {
  reply->run_id = r.run_id;
  if (!r.credential.empty()) reply->body = json{{"credential", r.credential}}.dump();
}
void EncodeReply(const EndRunReply& r, transport::Reply* reply) {
  reply->body = r.evaluation_json;
  reply->last_frame_committed = r.frames;
}
void EncodeReply(const AbortReply&, transport::Reply*) {}
void EncodeReply(const QueryRunsReply& r, transport::Reply* reply) {
  json arr = json::array();
  for (size_t i = 0; i < r.runs.size(); ++i) {
    json run = RunToJson(r.runs[i]);
    if (r.listing) {
      json metrics = json::object();  // counts as integers, as everywhere
      if (i < r.metrics.size()) {
        for (const auto& [k, v] : r.metrics[i]) {
          const dataset::MetricInfo* m = dataset::FindMetric(k);
          metrics[k] = m != nullptr && !m->percent ? json(static_cast<int64_t>(std::llround(v)))
                                                   : json(v);
        }
      }
      run["metrics"] = std::move(metrics);
      if (i < r.columns.size()) {
        json columns = json::object();
        for (const auto& [k, v] : r.columns[i]) {
          columns[k] = std::holds_alternative<double>(v) ? json(std::get<double>(v))
                                                         : json(std::get<std::string>(v));
        }
        run["columns"] = std::move(columns);
      }
    }
    arr.push_back(std::move(run));
  }
  reply->body = r.listing ? json{{"runs", arr}, {"total", r.total}, {"offset", r.offset}}.dump()
                          : arr.dump();
}
void EncodeReply(const UpdateRunReply& r, transport::Reply* reply) {
  reply->body = RunToJson(r.run).dump();
}
void EncodeReply(const DeleteRunReply&, transport::Reply*) {}
void EncodeReply(const SummaryReply& r, transport::Reply* reply) {
  json evaluation = nullptr;
  if (!r.evaluation_json.empty()) {
    evaluation = dataset::ParseJsonOrDiscarded(r.evaluation_json);
    if (evaluation.is_discarded()) evaluation = nullptr;  // stored by the server: never so
  }
  json config = nullptr;  // a configuration the server stored: always an object
  if (!r.run.info.config_json.empty()) {
    config = dataset::ParseJsonOrDiscarded(r.run.info.config_json);
    if (config.is_discarded()) config = r.run.info.config_json;
  }
  reply->body =
      json{{"run", RunToJson(r.run)}, {"config", config}, {"evaluation", evaluation}}.dump();
}
void EncodeReply(const StatusReply& r, transport::Reply* reply) {
  json stages = json::object();
  for (const auto& [name, snapshot] : r.stages) stages[name] = snapshot.ToJson();
  reply->body = json{
      {"version", r.version},
      {"active_runs", r.active_runs},
      {"workers", r.workers},
      {"wire_version", kWireVersion},
      {"stages",
       stages}}.dump();
}
void EncodeReply(const TracksReply& r, transport::Reply* reply) {
  json arr = json::array();
  for (const storage::TrackRow& t : r.tracks) {
    arr.push_back({{"frame", t.frame},
                   {"id", t.track_id},
                   {"x", t.box.x},
                   {"y", t.box.y},
                   {"z", t.box.z},
                   {"l", t.box.l},
                   {"w", t.box.w},
                   {"h", t.box.h},
                   {"yaw", t.box.yaw},
                   {"score", t.score},
                   {"type", t.type}});
  }
  reply->body = arr.dump();
}
namespace {

// A stored frame in an inputs reply: {"frame", "timestamp", "agents": [{"pose": [tx, tz, yaw],
// "boxes": [[x, y, z, l, w, h, yaw, score, type, alpha, x1, y1, x2, y2]]}], "ground_truth":
// null or [[id, type, truncation, occlusion, alpha, x1, y1, x2, y2, x, y, z, l, w, h, yaw,
// score]]}. Reals are written with their shortest round-trip form.
json FrameInputToJson(const storage::FrameInput& f) {
  json agents = json::array();
  for (const tracker::AgentFrame& a : f.agents) {
    json boxes = json::array();
    for (const tracker::Detection& d : a.detections) {
      boxes.push_back({d.box.x, d.box.y, d.box.z, d.box.l, d.box.w, d.box.h, d.box.yaw, d.score,
                       d.type, d.alpha, d.x1, d.y1, d.x2, d.y2});
    }
    agents.push_back(
        {{"pose", {a.ego_T_agent.tx, a.ego_T_agent.tz, a.ego_T_agent.yaw}}, {"boxes", boxes}});
  }
  json gt = nullptr;
  if (f.has_ground_truth) {
    gt = json::array();
    for (const eval::TrackingObject& o : f.ground_truth) {
      gt.push_back({o.track_id, o.type, o.truncation, o.occlusion, o.alpha, o.x1, o.y1, o.x2, o.y2,
                    o.box.x, o.box.y, o.box.z, o.box.l, o.box.w, o.box.h, o.box.yaw, o.score});
    }
  }
  return {{"frame", f.frame},
          {"timestamp", f.timestamp},
          {"agents", agents},
          {"ground_truth", gt}};
}

}  // namespace

void EncodeReply(const InputsReply& r, transport::Reply* reply) {
  json frames = json::array();
  for (const storage::FrameInput& f : r.frames) frames.push_back(FrameInputToJson(f));
  reply->body = json{{"frames", frames}, {"next", r.next}}.dump();
}

void EncodeReply(const ResumeReply& r, transport::Reply* reply) {
  reply->last_frame_committed = r.frames;
  reply->body = json{
      {"next_batch", r.next_batch},
      {"frames", r.frames},
      {"sequence", r.sequence},
      {"frame", r.frame},
      {"replayed",
       r.replayed}}.dump();
}
void EncodeReply(const BatchAck& r, transport::Reply* reply) {
  reply->last_frame_committed = r.frames;
  reply->body = json{{"batch", r.batch}, {"duplicate", r.duplicate}}.dump();
}

template <>
Result<BeginRunReply> DecodeReply(const transport::Reply& reply) {
  if (reply.run_id <= 0) {
    return ReplyError(ReplyWhat<BeginRunRequest>() + ": run_id: " + std::to_string(reply.run_id) +
                      " is not a run id");
  }
  BeginRunReply r{reply.run_id, ""};
  Fields f(reply.body, ReplyWhat<BeginRunRequest>(), ReplyError);
  f.Read("credential", &r.credential);
  CDKF_RETURN_IF_ERROR(f.status());
  return r;
}
template <>
Result<EndRunReply> DecodeReply(const transport::Reply& reply) {
  const json doc = dataset::ParseJsonOrDiscarded(reply.body);
  if (doc.is_discarded() || !doc.is_object()) {
    return ReplyError(ReplyWhat<EndRunRequest>() + ": the evaluation is not a JSON object");
  }
  return EndRunReply{reply.body, reply.last_frame_committed};
}
template <>
Result<AbortReply> DecodeReply(const transport::Reply&) {
  return AbortReply{};
}
template <>
Result<QueryRunsReply> DecodeReply(const transport::Reply& reply) {
  QueryRunsReply r;
  const std::string what = ReplyWhat<QueryRunsRequest>();
  const json doc = dataset::ParseJsonOrDiscarded(reply.body);
  if (doc.is_array()) {  // the plain form (or a server of an earlier version)
    CDKF_RETURN_IF_ERROR(ReadArray(reply.body, what, &r.runs, RunFromJson));
    r.total = static_cast<int64_t>(r.runs.size());
    return r;
  }
  Fields f(&doc, what, ReplyError);
  f.Read("total", &r.total);
  f.Read("offset", &r.offset);
  CDKF_RETURN_IF_ERROR(f.status());
  if (!doc.contains("runs") || !doc["runs"].is_array()) return ReplyError(what + ": runs: missing");
  r.listing = true;
  CDKF_RETURN_IF_ERROR(ReadArray(doc["runs"].dump(), what, &r.runs, RunFromJson));
  for (const json& run : doc["runs"]) {
    std::map<std::string, double> m;
    if (run.contains("metrics") && run["metrics"].is_object()) {
      for (const auto& [k, v] : run["metrics"].items())
        if (v.is_number()) m[k] = v.get<double>();
    }
    r.metrics.push_back(std::move(m));
    if (run.contains("columns") && run["columns"].is_object()) {
      std::map<std::string, std::variant<double, std::string>> c;
      for (const auto& [k, v] : run["columns"].items()) {
        if (v.is_number()) c[k] = v.get<double>();
        if (v.is_string()) c[k] = v.get<std::string>();
      }
      r.columns.push_back(std::move(c));
    }
  }
  return r;
}
template <>
Result<UpdateRunReply> DecodeReply(const transport::Reply& reply) {
  const json doc = dataset::ParseJsonOrDiscarded(reply.body);
  UpdateRunReply r;
  CDKF_RETURN_IF_ERROR(RunFromJson(doc.is_discarded() ? json(nullptr) : doc,
                                   ReplyWhat<UpdateRunRequest>(), &r.run));
  return r;
}
template <>
Result<DeleteRunReply> DecodeReply(const transport::Reply&) {
  return DeleteRunReply{};
}
template <>
Result<SummaryReply> DecodeReply(const transport::Reply& reply) {
  const std::string what = ReplyWhat<SummaryRequest>();
  Fields f(reply.body, what, ReplyError);
  CDKF_RETURN_IF_ERROR(f.status());
  if (!f.doc().is_object() || !f.doc().contains("run")) return ReplyError(what + ": run: missing");
  SummaryReply r;
  CDKF_RETURN_IF_ERROR(RunFromJson(f.doc()["run"], what + ": run", &r.run));
  if (f.doc().contains("config") && !f.doc()["config"].is_null()) {
    const json& c = f.doc()["config"];
    r.run.info.config_json = c.is_string() ? c.get<std::string>() : c.dump();
  }
  if (f.doc().contains("evaluation") && !f.doc()["evaluation"].is_null()) {
    if (!f.doc()["evaluation"].is_object()) return ReplyError(what + ": evaluation: not an object");
    r.evaluation_json = f.doc()["evaluation"].dump();
  }
  return r;
}
template <>
Result<StatusReply> DecodeReply(const transport::Reply& reply) {
  const std::string what = ReplyWhat<StatusRequest>();
  StatusReply r;
  Fields f(reply.body, what, ReplyError);
  f.Read("version", &r.version);
  f.Read("workers", &r.workers);
  CDKF_RETURN_IF_ERROR(f.status());
  const json& doc = f.doc();
  if (doc.contains("active_runs")) {
    if (!doc["active_runs"].is_array()) return ReplyError(what + ": active_runs: not an array");
    for (const json& id : doc["active_runs"]) {
      if (!id.is_number_integer()) return ReplyError(what + ": active_runs: not run ids");
      r.active_runs.push_back(id.get<int64_t>());
    }
  }
  if (doc.contains("stages")) {  // servers before stage timing have none
    if (!doc["stages"].is_object()) return ReplyError(what + ": stages: not an object");
    for (const auto& [name, h] : doc["stages"].items()) {
      Result<LatencyHistogram::Snapshot> s = LatencyHistogram::Snapshot::FromJson(h);
      if (!s.ok()) return ReplyError(what + ": stages." + name + ": " + s.status().message());
      r.stages.emplace_back(name, *s);
    }
  }
  return r;
}
namespace {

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

Status FrameInputFromJson(const json& j, const std::string& what, const std::string& sequence,
                          storage::FrameInput* f) {
  Fields fields(&j, what, ReplyError);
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

}  // namespace

template <>
Result<InputsReply> DecodeReply(const transport::Reply& reply) {
  const std::string what = ReplyWhat<InputsRequest>();
  Fields f(reply.body, what, ReplyError);
  InputsReply r;
  f.Read("next", &r.next);
  CDKF_RETURN_IF_ERROR(f.status());
  const json& doc = f.doc();
  if (!doc.contains("frames") || !doc["frames"].is_array()) {
    return ReplyError(what + ": frames: expected an array");
  }
  for (size_t i = 0; i < doc["frames"].size(); ++i) {
    storage::FrameInput frame;
    CDKF_RETURN_IF_ERROR(FrameInputFromJson(doc["frames"][i],
                                            what + ": frames[" + std::to_string(i) + "]", "",
                                            &frame));
    r.frames.push_back(std::move(frame));
  }
  return r;
}

template <>
Result<TracksReply> DecodeReply(const transport::Reply& reply) {
  TracksReply r;
  CDKF_RETURN_IF_ERROR(ReadArray(reply.body, ReplyWhat<TracksRequest>(), &r.tracks,
                                 [](const json& j, const std::string& what, storage::TrackRow* t) {
                                   Fields f(&j, what, ReplyError);
                                   f.Read("frame", &t->frame);
                                   f.Read("id", &t->track_id);
                                   f.Read("x", &t->box.x);
                                   f.Read("y", &t->box.y);
                                   f.Read("z", &t->box.z);
                                   f.Read("l", &t->box.l);
                                   f.Read("w", &t->box.w);
                                   f.Read("h", &t->box.h);
                                   f.Read("yaw", &t->box.yaw);
                                   f.Read("score", &t->score);
                                   f.Read("type", &t->type);
                                   return f.status();
                                 }));
  return r;
}
template <>
Result<ResumeReply> DecodeReply(const transport::Reply& reply) {
  ResumeReply r;
  Fields f(reply.body, ReplyWhat<ResumeRequest>(), ReplyError);
  f.Read("next_batch", &r.next_batch);
  f.Read("frames", &r.frames);
  f.Read("sequence", &r.sequence);
  f.Read("frame", &r.frame);
  f.Read("replayed", &r.replayed);
  CDKF_RETURN_IF_ERROR(f.status());
  return r;
}
template <>
Result<BatchAck> DecodeReply(const transport::Reply& reply) {
  BatchAck r;
  Fields f(reply.body, "batch acknowledgement", ReplyError);
  f.Read("batch", &r.batch);
  f.Read("duplicate", &r.duplicate);
  CDKF_RETURN_IF_ERROR(f.status());
  r.frames = reply.last_frame_committed;
  return r;
}

}  // namespace cdkf::protocol
