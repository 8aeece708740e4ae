#include "request_handlers.h"

#include <exception>

namespace cdkf::server {

namespace {

// Decodes the request as Req, runs the handler, encodes its reply.
template <typename Req, typename Handler>
transport::Reply Serve(const transport::Request& request, Handler&& handler) {
  transport::Reply reply = ReplyTo(request);
  Result<Req> decoded = protocol::DecodeRequest<Req>(request);
  if (!decoded.ok()) {
    Fail(&reply, decoded.status());
    return reply;
  }
  Result<typename Req::Reply> answer = handler(*decoded);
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

transport::Reply RequestHandlers::Handle(const transport::Request& request,
                                         const std::string& sender) {
  using protocol::RequestKind;
  try {
    switch (static_cast<RequestKind>(request.kind)) {
      case RequestKind::kBeginRun:
        return Serve<protocol::BeginRunRequest>(request, [&](const auto& r) {
          return BeginRun(r, {sender, request.request_id});
        });
      case RequestKind::kAbort:
        return Serve<protocol::AbortRequest>(request, [&](const auto& r) {
          return Abort(r, sender);
        });
      case RequestKind::kQueryRuns:
        return Serve<protocol::QueryRunsRequest>(request,
                                                 [&](const auto& r) { return QueryRuns(r); });
      case RequestKind::kSummary:
        return Serve<protocol::SummaryRequest>(request, [&](const auto& r) { return Summary(r); });
      case RequestKind::kStatus:
        return Serve<protocol::StatusRequest>(request, [&](const auto& r) { return Status(r); });
      case RequestKind::kTracks:
        return Serve<protocol::TracksRequest>(request, [&](const auto& r) { return Tracks(r); });
      case RequestKind::kResume:
        return Serve<protocol::ResumeRequest>(request, [&](const auto& r) {
          return Resume(r, sender);
        });
      case RequestKind::kEndRun:
        break;  // queued behind the run's batches by the front end, never handled here
    }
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

Result<protocol::BeginRunReply> RequestHandlers::BeginRun(
    const protocol::BeginRunRequest& r, const std::pair<std::string, int64_t>& sender) {
  if (auto it = begun_.find(sender); it != begun_.end()) return it->second;
  RunSpec spec;
  spec.name = r.name;
  spec.preset = r.preset;
  spec.config_json = r.config;
  spec.dataset = r.dataset;
  spec.protocol = r.protocol;
  spec.iou = r.iou;
  CDKF_ASSIGN_OR_RETURN(BegunRun run,
                        ctx_.service->BeginRun(spec, Caller{sender.first, "", false}));
  begun_[sender] = protocol::BeginRunReply{run.run, run.credential};
  begun_order_.push_back(sender);
  if (begun_order_.size() > kBegunMemory) {
    begun_.erase(begun_order_.front());
    begun_order_.pop_front();
  }
  return begun_[sender];
}

Result<protocol::AbortReply> RequestHandlers::Abort(const protocol::AbortRequest& r,
                                                   const std::string& sender) {
  CDKF_RETURN_IF_ERROR(
      ctx_.service->AbortRun(r.run_id, r.reason, Caller{sender, r.credential, false}));
  return protocol::AbortReply{};
}

Result<protocol::QueryRunsReply> RequestHandlers::QueryRuns(const protocol::QueryRunsRequest& r) {
  std::optional<storage::RunStatus> status;
  if (!r.status.empty()) {
    CDKF_ASSIGN_OR_RETURN(status, storage::ParseRunStatus(r.status));
  }
  CDKF_ASSIGN_OR_RETURN(std::vector<storage::RunRow> runs,
                        ctx_.service->ListRuns(r.name, r.preset, status));
  return protocol::QueryRunsReply{std::move(runs)};
}

Result<protocol::SummaryReply> RequestHandlers::Summary(const protocol::SummaryRequest& r) {
  protocol::SummaryReply reply;
  CDKF_ASSIGN_OR_RETURN(reply.run, ctx_.service->GetRun(r.run_id));
  // No evaluation yet (running, interrupted) is a summary without one, not an error.
  if (Result<std::string> e = ctx_.service->GetEvaluation(r.run_id); e.ok()) {
    reply.evaluation_json = std::move(*e);
  }
  return reply;
}

Result<protocol::StatusReply> RequestHandlers::Status(const protocol::StatusRequest&) {
  return protocol::StatusReply{ctx_.version, ctx_.service->ActiveRuns(), ctx_.workers,
                               ctx_.stages->Read()};
}

Result<protocol::TracksReply> RequestHandlers::Tracks(const protocol::TracksRequest& r) {
  std::optional<int> frame;
  if (r.frame >= 0) frame = r.frame;
  CDKF_ASSIGN_OR_RETURN(std::vector<storage::TrackRow> tracks,
                        ctx_.service->GetTracks(r.run_id, r.sequence, frame));
  return protocol::TracksReply{std::move(tracks)};
}

Result<protocol::ResumeReply> RequestHandlers::Resume(const protocol::ResumeRequest& r,
                                                     const std::string& sender) {
  CDKF_ASSIGN_OR_RETURN(ResumePoint p,
                        ctx_.service->ResumeRun(r.run_id, Caller{sender, r.credential, false}));
  return protocol::ResumeReply{p.next_batch, p.frames_committed, p.sequence, p.frame, p.replayed};
}

}  // namespace cdkf::server
