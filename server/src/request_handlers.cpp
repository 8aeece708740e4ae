#include "request_handlers.h"

#include <algorithm>
#include <exception>
#include <optional>
#include <type_traits>

#include "cdkf/protocol/request_kinds.h"
#include "cdkf/protocol/run_query.h"

namespace cdkf::server {

namespace {

// The sender of a request with the run credential the request presents.
Caller Presenting(const Caller& from, const std::string& credential) {
  Caller caller = from;
  caller.credential = credential;
  return caller;
}

// Decodes the request as Req, runs the handler, encodes its reply.
template <typename Req, typename Handler>
transport::Reply Serve(const transport::Request& request, Handler&& handler) {
  transport::Reply reply = ReplyTo(request);
  Result<Req> decoded = protocol::DecodeRequest<Req>(request);
  if (!decoded.ok()) {
    Fail(&reply, decoded.status());
    return reply;
  }
  Result<protocol::ReplyOf<Req>> answer = handler(*decoded);
  if (!answer.ok()) {
    Fail(&reply, answer.status());
    return reply;
  }
  protocol::EncodeReply(*answer, &reply);
  return reply;
}

}  // namespace

transport::Reply ReplyTo(const transport::Request& request) {
  transport::Reply r;
  r.client_id = request.client_id;
  r.request_id = request.request_id;
  r.run_id = request.run_id;
  return r;
}

void Fail(transport::Reply* reply, const cdkf::Status& status, const std::string& prefix) {
  reply->code = protocol::ReplyCodeOf(status);
  reply->message = prefix + status.message();
}

transport::Reply RequestHandlers::Handle(const transport::Request& request, const Caller& from) {
  try {
    std::optional<transport::Reply> reply;
    protocol::VisitKind(request.kind, [&](auto kind) {
      using Req = typename decltype(kind)::type;
      // EndRun is queued behind the run's batches by the front end, never handled here.
      if constexpr (protocol::RequestTraits<Req>::kLane != protocol::Lane::kEndRun) {
        reply = Serve<Req>(request, [&](const Req& r) {
          if constexpr (std::is_same_v<Req, protocol::BeginRunRequest>) {
            return Answer(r, from, request.request_id);
          } else {
            return Answer(r, from);
          }
        });
      }
    });
    if (reply) return std::move(*reply);
  } catch (const std::exception& e) {  // e.g. bad_alloc: answer, and keep serving
    transport::Reply reply = ReplyTo(request);
    Fail(&reply, Status::Internal(std::string("internal error: ") + e.what()));
    return reply;
  }
  transport::Reply reply = ReplyTo(request);
  reply.code = protocol::kBadRequest;
  reply.message = "unknown request kind " + std::to_string(request.kind);
  return reply;
}

Result<protocol::BeginRunReply> RequestHandlers::Answer(const protocol::BeginRunRequest& r,
                                                        const Caller& from, int64_t request_id) {
  // Keyed by the participant, not the identity: two processes of one identity are two clients.
  const std::pair<std::string, int64_t> sender{from.client_id, request_id};
  if (auto it = begun_.find(sender); it != begun_.end()) return it->second;
  if (r.request_key.size() > protocol::kMaxRequestKeyBytes) {
    return Status::InvalidArgument(
        "begin run: request_key: " + std::to_string(r.request_key.size()) +
        " bytes, the limit is " + std::to_string(protocol::kMaxRequestKeyBytes));
  }
  const std::pair<std::string, std::string> keyed{from.OwnerKey(), r.request_key};
  if (!r.request_key.empty()) {
    if (auto it = keyed_.find(keyed); it != keyed_.end()) return it->second;
  }
  RunSpec spec;
  spec.name = r.name;
  spec.preset = r.preset;
  spec.config_json = r.config;
  spec.dataset = r.dataset;
  spec.protocol = r.protocol;
  spec.iou = r.iou;
  spec.tags = r.tags;
  spec.note = r.note;
  spec.client_version = r.client_version;
  spec.source_commit = r.source_commit;
  spec.agents_json = protocol::AgentsToJson(r.agents).dump();
  CDKF_ASSIGN_OR_RETURN(BegunRun run, ctx_.service->BeginRun(spec, from));
  const protocol::BeginRunReply reply{run.run, run.credential};
  begun_[sender] = reply;
  begun_order_.push_back(sender);
  if (begun_order_.size() > kBegunMemory) {
    begun_.erase(begun_order_.front());
    begun_order_.pop_front();
  }
  if (!r.request_key.empty()) {
    keyed_[keyed] = reply;
    keyed_order_.push_back(keyed);
    if (keyed_order_.size() > kBegunMemory) {
      keyed_.erase(keyed_order_.front());
      keyed_order_.pop_front();
    }
  }
  return reply;
}

Result<protocol::AbortReply> RequestHandlers::Answer(const protocol::AbortRequest& r,
                                                     const Caller& from) {
  CDKF_RETURN_IF_ERROR(MayChange(r.run_id, from, "abort run " + std::to_string(r.run_id)));
  CDKF_RETURN_IF_ERROR(ctx_.service->AbortRun(r.run_id, r.reason, Presenting(from, r.credential)));
  return protocol::AbortReply{};
}

cdkf::Status RequestHandlers::MayRead(int64_t run, const Caller& from) const {
  if (!ctx_.private_runs || from.local) return Status::Ok();
  Result<storage::RunRow> row = ctx_.service->GetRun(run);
  if (!row.ok()) return row.status();
  if (row->info.owner == from.OwnerKey()) return Status::Ok();
  // Word for word the store's answer for a run that does not exist.
  const std::string n = std::to_string(run);
  return Status::NotFound("get run " + n + ": no run with id " + n);
}

cdkf::Status RequestHandlers::MayChange(int64_t run, const Caller& from,
                                        const std::string& what) const {
  return MayRead(run, from).WithPrefix(what);
}

namespace {

// The listing reads the service, which reports a failure it has not stored yet.
class ServiceReader final : public protocol::RunReader {
 public:
  explicit ServiceReader(TrackingService& service) : service_(service) {}
  Result<std::vector<storage::RunRow>> ListRuns(const storage::RunFilter& filter) override {
    return service_.ListRuns(filter);
  }
  Result<int64_t> CountRuns(const storage::RunFilter& filter) override {
    return service_.CountRuns(filter);
  }
  Result<std::string> GetEvaluation(int64_t run) override { return service_.GetEvaluation(run); }

 private:
  TrackingService& service_;
};

}  // namespace

Result<protocol::UpdateRunReply> RequestHandlers::Answer(const protocol::UpdateRunRequest& r,
                                                         const Caller& from) {
  CDKF_RETURN_IF_ERROR(MayRead(r.run_id, from));
  storage::RunMetadataChange change;
  change.set_tags = r.set_tags;
  change.remove_tags = r.remove_tags;
  change.note = r.note;
  CDKF_ASSIGN_OR_RETURN(storage::RunRow row,
                        ctx_.service->UpdateRun(r.run_id, change, Presenting(from, r.credential)));
  return protocol::UpdateRunReply{std::move(row)};
}

Result<protocol::DeleteRunReply> RequestHandlers::Answer(const protocol::DeleteRunRequest& r,
                                                         const Caller& from) {
  CDKF_RETURN_IF_ERROR(MayRead(r.run_id, from));
  CDKF_RETURN_IF_ERROR(ctx_.service->DeleteRun(r.run_id, Presenting(from, r.credential)));
  return protocol::DeleteRunReply{};
}

Result<protocol::QueryRunsReply> RequestHandlers::Answer(const protocol::QueryRunsRequest& r,
                                                         const Caller& from) {
  if (r.listing) {
    ServiceReader reader(*ctx_.service);
    const bool all = !ctx_.private_runs || from.local;
    return protocol::AnswerQueryRuns(r, reader, all ? std::string() : from.OwnerKey());
  }
  std::optional<storage::RunStatus> status;
  if (!r.status.empty()) {
    CDKF_ASSIGN_OR_RETURN(status, storage::ParseRunStatus(r.status));
  }
  CDKF_ASSIGN_OR_RETURN(std::vector<storage::RunRow> runs,
                        ctx_.service->ListRuns(r.name, r.preset, status));
  if (ctx_.private_runs && !from.local) {
    const std::string mine = from.OwnerKey();
    std::erase_if(runs, [&](const storage::RunRow& row) { return row.info.owner != mine; });
  }
  return protocol::QueryRunsReply{std::move(runs)};
}

Result<protocol::SummaryReply> RequestHandlers::Answer(const protocol::SummaryRequest& r,
                                                       const Caller& from) {
  CDKF_RETURN_IF_ERROR(MayRead(r.run_id, from));
  protocol::SummaryReply reply;
  CDKF_ASSIGN_OR_RETURN(reply.run, ctx_.service->GetRun(r.run_id));
  // No evaluation yet (running, interrupted) is a summary without one, not an error.
  if (Result<std::string> e = ctx_.service->GetEvaluation(r.run_id); e.ok()) {
    reply.evaluation_json = std::move(*e);
  }
  return reply;
}

Result<protocol::StatusReply> RequestHandlers::Answer(const protocol::StatusRequest&,
                                                      const Caller&) {
  return protocol::StatusReply{ctx_.version, ctx_.service->ActiveRuns(), ctx_.workers,
                               ctx_.stages->Read()};
}

Result<protocol::TracksReply> RequestHandlers::Answer(const protocol::TracksRequest& r,
                                                      const Caller& from) {
  CDKF_RETURN_IF_ERROR(MayRead(r.run_id, from));
  std::optional<int> frame;
  if (r.frame >= 0) frame = r.frame;
  CDKF_ASSIGN_OR_RETURN(std::vector<storage::TrackRow> tracks,
                        ctx_.service->GetTracks(r.run_id, r.sequence, frame));
  return protocol::TracksReply{std::move(tracks)};
}

Result<protocol::InputsReply> RequestHandlers::Answer(const protocol::InputsRequest& r,
                                                      const Caller& from) {
  CDKF_RETURN_IF_ERROR(MayRead(r.run_id, from));
  protocol::InputsReply reply;
  CDKF_ASSIGN_OR_RETURN(
      reply.frames, ctx_.service->GetInputs(
                        r.run_id, r.sequence, r.first,
                        std::min(r.max_frames, protocol::kMaxInputFramesPerReply), &reply.next));
  return reply;
}

Result<protocol::ResumeReply> RequestHandlers::Answer(const protocol::ResumeRequest& r,
                                                      const Caller& from) {
  CDKF_RETURN_IF_ERROR(MayChange(r.run_id, from, "resume run " + std::to_string(r.run_id)));
  CDKF_ASSIGN_OR_RETURN(ResumePoint p,
                        ctx_.service->ResumeRun(r.run_id, Presenting(from, r.credential)));
  return protocol::ResumeReply{p.next_batch, p.frames_committed, p.sequence, p.frame, p.replayed};
}

}  // namespace cdkf::server
