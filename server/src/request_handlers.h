// RequestHandlers: the answer to each request kind, one Answer overload each, on typed messages
// (protocol/messages.h): nothing here sees a JSON body. Handle() decodes a wire Request as the
// table of request kinds (protocol/request_kinds.h) says, calls its Answer and encodes the
// Reply; the DDS front end calls it where the kind's Lane says (dds_frontend.cpp). EndRun is not
// here: it is queued behind the run's batches and answered by the committer.
//
// Thread-compatible: BeginRun's memory of begun runs (by request id and by request key) is for
// the request thread only; the other handlers keep no state and may run on any thread. The caller
// of a request that changes a run is its sender (the DDS participant that wrote it, not the
// client id the request claims, and its identity when the front end knows one) with the
// credential it gives. With Context::private_runs a caller sees only its own runs.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <string>
#include <utility>

#include "cdkf/protocol/messages.h"
#include "cdkf/server/tracking_service.h"
#include "service_stages.h"

namespace cdkf::server {

class RequestHandlers {
 public:
  struct Context {
    TrackingService* service = nullptr;
    std::string version;
    int workers = 0;
    const ServiceStages* stages = nullptr;
    bool private_runs = false;  // runs, summaries and tracks only of the caller's own runs
  };
  explicit RequestHandlers(Context context) : ctx_(std::move(context)) {}

  // The reply to `request` (its ids echoed; an error code and message on failure). `from` is who
  // wrote it (its participant GUID and identity, without a credential): what a run's owner is.
  transport::Reply Handle(const transport::Request& request, const Caller& from);

  Result<protocol::BeginRunReply> Answer(const protocol::BeginRunRequest& r, const Caller& from,
                                         int64_t request_id);
  Result<protocol::AbortReply> Answer(const protocol::AbortRequest& r, const Caller& from);
  Result<protocol::QueryRunsReply> Answer(const protocol::QueryRunsRequest& r, const Caller& from);
  Result<protocol::SummaryReply> Answer(const protocol::SummaryRequest& r, const Caller& from);
  Result<protocol::StatusReply> Answer(const protocol::StatusRequest& r, const Caller& from);
  Result<protocol::TracksReply> Answer(const protocol::TracksRequest& r, const Caller& from);
  Result<protocol::InputsReply> Answer(const protocol::InputsRequest& r, const Caller& from);
  Result<protocol::ResumeReply> Answer(const protocol::ResumeRequest& r, const Caller& from);
  Result<protocol::UpdateRunReply> Answer(const protocol::UpdateRunRequest& r, const Caller& from);
  Result<protocol::DeleteRunReply> Answer(const protocol::DeleteRunRequest& r, const Caller& from);

 private:
  // Under private_runs, NotFound for another caller's run worded as for a run that does not exist
  // (whether it exists is not told); OK otherwise.
  cdkf::Status MayRead(int64_t run, const Caller& from) const;
  // The same for a request that changes a run (`what`: "abort run N", "resume run N"): another
  // caller's run, and a run that does not exist, are answered with the service's words for a
  // run that does not exist, before anything else is checked (not its status, not the limits).
  cdkf::Status MayChange(int64_t run, const Caller& from, const std::string& what) const;

  Context ctx_;
  // The runs begun for recent (sender, request id)s, so that a resent BeginRun (a client resends
  // a request it got no answer to in time) gets the same run, not a second one; keyed by the
  // sender, so that nobody else gets its reply (and credential) by copying the request.
  static constexpr size_t kBegunMemory = 4096;
  std::map<std::pair<std::string, int64_t>, protocol::BeginRunReply> begun_;
  std::deque<std::pair<std::string, int64_t>> begun_order_;
  // The same by the request key a client puts in its BeginRun (protocol::BeginRunRequest::
  // request_key), keyed by the owner (Caller::OwnerKey): a BeginRun the client sends again in a
  // new request after its reply was lost gets the run (and credential) begun the first time.
  std::map<std::pair<std::string, std::string>, protocol::BeginRunReply> keyed_;
  std::deque<std::pair<std::string, std::string>> keyed_order_;
};

// A reply to `request` with its ids and run id, code OK.
transport::Reply ReplyTo(const transport::Request& request);
// Sets a reply's code and message from a failed status.
void Fail(transport::Reply* reply, const cdkf::Status& status, const std::string& prefix = "");

}  // namespace cdkf::server
