#include "cdkf/protocol/messages.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <type_traits>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/protocol/request_kinds.h"
#include "json_fields.h"
#include "message_fields.h"
#include "row_json.h"

namespace cdkf::protocol {

using nlohmann::json;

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

json SummaryEvaluation(const SummaryReply& r) {
  if (r.evaluation_json.empty()) return nullptr;
  json evaluation = dataset::ParseJsonOrDiscarded(r.evaluation_json);
  return evaluation.is_discarded() ? json(nullptr) : evaluation;
}

json SummaryConfig(const SummaryReply& r) {
  if (r.run.info.config_json.empty()) return nullptr;
  json config = dataset::ParseJsonOrDiscarded(r.run.info.config_json);
  return config.is_discarded() ? json(r.run.info.config_json) : config;
}

namespace {

template <typename T>
std::string RequestWhat() {
  return std::string(RequestTraits<T>::kName) + " request";
}
// "begin_run reply": the name of a reply type's row in decoding errors.
template <typename Reply>
constexpr const char* kReplyWhat = nullptr;
#define CDKF_REPLY_WHAT(kind, name, Req, Rep, lane, holder) \
  template <>                                               \
  constexpr const char* kReplyWhat<Rep> = name " reply";
CDKF_REQUEST_KINDS(CDKF_REPLY_WHAT)
#undef CDKF_REPLY_WHAT
template <>
constexpr const char* kReplyWhat<BatchAck> = "batch acknowledgement";

// Whether a message's body has fields (message_fields.h).
template <typename T>
constexpr bool kHasFields = requires(T& r, FieldReader& v) {
  VisitFields(r, v);
};

// ---- Checks beyond the fields' types -------------------------------------------------------

template <typename T>
Status CheckRequest(const T&) {
  return Status::Ok();
}
Status CheckRequest(const QueryRunsRequest& r) {
  if (r.limit < 0 || r.offset < 0) {
    return RequestError(RequestWhat<QueryRunsRequest>() +
                        ": limit and offset must not be negative");
  }
  return Status::Ok();
}
Status CheckRequest(const InputsRequest& r) {
  if (r.max_frames < 1) {
    return RequestError(RequestWhat<InputsRequest>() + ": max_frames: expected at least 1, got " +
                        std::to_string(r.max_frames));
  }
  return Status::Ok();
}

// ---- A reply's envelope: the fields outside its body ---------------------------------------

template <typename T>
void ToEnvelope(const T&, transport::Reply*) {}
void ToEnvelope(const BeginRunReply& r, transport::Reply* reply) { reply->run_id = r.run_id; }
void ToEnvelope(const EndRunReply& r, transport::Reply* reply) {
  reply->last_frame_committed = r.frames;
}
void ToEnvelope(const ResumeReply& r, transport::Reply* reply) {
  reply->last_frame_committed = r.frames;  // and in the body, where the client reads it
}
void ToEnvelope(const BatchAck& r, transport::Reply* reply) {
  reply->last_frame_committed = r.frames;
}

template <typename T>
Status FromEnvelope(const transport::Reply&, T*) {
  return Status::Ok();
}
Status FromEnvelope(const transport::Reply& reply, BeginRunReply* r) {
  if (reply.run_id <= 0) {
    return ReplyError(std::string(kReplyWhat<BeginRunReply>) +
                      ": run_id: " + std::to_string(reply.run_id) + " is not a run id");
  }
  r->run_id = reply.run_id;
  return Status::Ok();
}
Status FromEnvelope(const transport::Reply& reply, EndRunReply* r) {
  r->frames = reply.last_frame_committed;
  return Status::Ok();
}
Status FromEnvelope(const transport::Reply& reply, BatchAck* r) {
  r->frames = reply.last_frame_committed;
  return Status::Ok();
}

// ---- Reply bodies: by the field list, or written out where a body is not one object of
// fields (an array, nested rows, a stored document) ------------------------------------------

template <typename T>
void EncodeBody(const T& r, transport::Reply* reply) {
  if constexpr (kHasFields<T>) {
    FieldWriter w;
    VisitFields(r, w);
    if (!w.body().is_null()) reply->body = w.body().dump();
  }
}

template <typename T>
Status DecodeBody(const transport::Reply& reply, T* r) {
  if constexpr (kHasFields<T>) {
    FieldReader f(reply.body, kReplyWhat<T>, ReplyError);
    VisitFields(*r, f);
    return f.status();
  }
  return Status::Ok();
}

void EncodeBody(const EndRunReply& r, transport::Reply* reply) { reply->body = r.evaluation_json; }
Status DecodeBody(const transport::Reply& reply, EndRunReply* r) {
  const json doc = dataset::ParseJsonOrDiscarded(reply.body);
  if (doc.is_discarded() || !doc.is_object()) {
    return ReplyError(std::string(kReplyWhat<EndRunReply>) +
                      ": the evaluation is not a JSON object");
  }
  r->evaluation_json = reply.body;
  return Status::Ok();
}

void EncodeBody(const QueryRunsReply& r, transport::Reply* reply) {
  json arr = json::array();
  for (size_t i = 0; i < r.runs.size(); ++i) {
    json run = RunToJson(r.runs[i]);
    if (r.listing) {
      json metrics = json::object();  // counts as integers, as everywhere
      if (i < r.metrics.size()) {
        for (const auto& [k, v] : r.metrics[i]) {
          const dataset::MetricInfo* m = dataset::FindMetric(k);
          metrics[k] =
              m != nullptr && !m->percent ? json(static_cast<int64_t>(std::llround(v))) : json(v);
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
  reply->body =
      r.listing ? json{{"runs", arr}, {"total", r.total}, {"offset", r.offset}}.dump() : arr.dump();
}
void EncodeBody(const UpdateRunReply& r, transport::Reply* reply) {
  reply->body = RunToJson(r.run).dump();
}
void EncodeBody(const SummaryReply& r, transport::Reply* reply) {
  reply->body = json{{"run", RunToJson(r.run)},
                     {"config", SummaryConfig(r)},
                     {"evaluation", SummaryEvaluation(r)}}
                    .dump();
}
void EncodeBody(const StatusReply& r, transport::Reply* reply) {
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
void EncodeBody(const TracksReply& r, transport::Reply* reply) {
  json arr = json::array();
  for (const storage::TrackRow& t : r.tracks) arr.push_back(TrackToJson(t));
  reply->body = arr.dump();
}
void EncodeBody(const InputsReply& r, transport::Reply* reply) {
  json frames = json::array();
  for (const storage::FrameInput& f : r.frames) frames.push_back(FrameInputToJson(f));
  reply->body = json{{"frames", frames}, {"next", r.next}}.dump();
}

Status DecodeBody(const transport::Reply& reply, QueryRunsReply* out) {
  QueryRunsReply& r = *out;
  const std::string what = kReplyWhat<QueryRunsReply>;
  const json doc = dataset::ParseJsonOrDiscarded(reply.body);
  if (doc.is_array()) {  // the plain form (or a server of an earlier version)
    CDKF_RETURN_IF_ERROR(ReadJsonArray(doc, what, &r.runs, RunFromJson));
    r.total = static_cast<int64_t>(r.runs.size());
    return Status::Ok();
  }
  FieldReader f(&doc, what, ReplyError);
  f.Read("total", &r.total);
  f.Read("offset", &r.offset);
  CDKF_RETURN_IF_ERROR(f.status());
  if (!doc.contains("runs") || !doc["runs"].is_array()) return ReplyError(what + ": runs: missing");
  r.listing = true;
  CDKF_RETURN_IF_ERROR(ReadJsonArray(doc["runs"], what, &r.runs, RunFromJson));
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
  return Status::Ok();
}
Status DecodeBody(const transport::Reply& reply, UpdateRunReply* r) {
  const json doc = dataset::ParseJsonOrDiscarded(reply.body);
  return RunFromJson(doc.is_discarded() ? json(nullptr) : doc, kReplyWhat<UpdateRunReply>, &r->run);
}
Status DecodeBody(const transport::Reply& reply, SummaryReply* out) {
  const std::string what = kReplyWhat<SummaryReply>;
  FieldReader f(reply.body, what, ReplyError);
  CDKF_RETURN_IF_ERROR(f.status());
  if (!f.doc().is_object() || !f.doc().contains("run")) return ReplyError(what + ": run: missing");
  SummaryReply& r = *out;
  CDKF_RETURN_IF_ERROR(RunFromJson(f.doc()["run"], what + ": run", &r.run));
  if (f.doc().contains("config") && !f.doc()["config"].is_null()) {
    const json& c = f.doc()["config"];
    r.run.info.config_json = c.is_string() ? c.get<std::string>() : c.dump();
  }
  if (f.doc().contains("evaluation") && !f.doc()["evaluation"].is_null()) {
    if (!f.doc()["evaluation"].is_object()) return ReplyError(what + ": evaluation: not an object");
    r.evaluation_json = f.doc()["evaluation"].dump();
  }
  return Status::Ok();
}
Status DecodeBody(const transport::Reply& reply, StatusReply* out) {
  const std::string what = kReplyWhat<StatusReply>;
  StatusReply& r = *out;
  FieldReader f(reply.body, what, ReplyError);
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
  return Status::Ok();
}
Status DecodeBody(const transport::Reply& reply, InputsReply* out) {
  const std::string what = kReplyWhat<InputsReply>;
  FieldReader f(reply.body, what, ReplyError);
  InputsReply& r = *out;
  f.Read("next", &r.next);
  CDKF_RETURN_IF_ERROR(f.status());
  const json& doc = f.doc();
  if (!doc.contains("frames") || !doc["frames"].is_array()) {
    return ReplyError(what + ": frames: expected an array");
  }
  for (size_t i = 0; i < doc["frames"].size(); ++i) {
    storage::FrameInput frame;
    CDKF_RETURN_IF_ERROR(FrameInputFromJson(
        doc["frames"][i], what + ": frames[" + std::to_string(i) + "]", "", &frame));
    r.frames.push_back(std::move(frame));
  }
  return Status::Ok();
}

Status DecodeBody(const transport::Reply& reply, TracksReply* r) {
  return ReadArray(reply.body, kReplyWhat<TracksReply>, &r->tracks, TrackFromJson);
}

}  // namespace

// ---- The codecs of every row of the table ---------------------------------------------------

template <typename T>
transport::Request EncodeRequest(const T& r) {
  transport::Request wire;
  wire.kind = static_cast<int32_t>(RequestTraits<T>::kKind);
  if constexpr (requires { r.run_id; }) wire.run_id = r.run_id;
  if constexpr (kHasFields<T>) {
    FieldWriter w;
    VisitFields(r, w);
    if (!w.body().is_null()) wire.body = w.body().dump();
  }
  return wire;
}

template <typename T>
Result<T> DecodeRequest(const transport::Request& request) {
  T r;
  if constexpr (requires { r.run_id; }) r.run_id = request.run_id;
  if constexpr (kHasFields<T>) {
    FieldReader f(request.body, RequestWhat<T>(), RequestError);
    VisitFields(r, f);
    CDKF_RETURN_IF_ERROR(f.status());
  }
  CDKF_RETURN_IF_ERROR(CheckRequest(r));
  return r;
}

template <typename T>
void EncodeReply(const T& r, transport::Reply* reply) {
  ToEnvelope(r, reply);
  EncodeBody(r, reply);
}

template <typename T>
Result<T> DecodeReply(const transport::Reply& reply) {
  T r;
  CDKF_RETURN_IF_ERROR(FromEnvelope(reply, &r));
  CDKF_RETURN_IF_ERROR(DecodeBody(reply, &r));
  return r;
}

#define CDKF_INSTANTIATE_CODECS(kind, name, Req, Rep, lane, holder)   \
  template transport::Request EncodeRequest<Req>(const Req&);         \
  template Result<Req> DecodeRequest<Req>(const transport::Request&); \
  template void EncodeReply<Rep>(const Rep&, transport::Reply*);      \
  template Result<Rep> DecodeReply<Rep>(const transport::Reply&);
CDKF_REQUEST_KINDS(CDKF_INSTANTIATE_CODECS)
#undef CDKF_INSTANTIATE_CODECS
template void EncodeReply<BatchAck>(const BatchAck&, transport::Reply*);
template Result<BatchAck> DecodeReply<BatchAck>(const transport::Reply&);

}  // namespace cdkf::protocol
