// Request/reply over Cyclone DDS for the cdkf client: a Session joins DDS, correlates replies by
// (client_id, request_id), retries a request that is not answered within the timeout (where
// servers share a database, addressed to one of them, another at each retry), and
// streams frame batches with a window of batches in flight, resending any batch whose
// acknowledgement does not come in time. Not thread-safe: one Session per thread.
//
// Server announcements (protocol/announcement.h) are claims: the session refuses to mix two
// databases, and picks a --shared server to address, only among the servers that answered a
// probe from their own participant (protocol/server_probe.h). When the server it talks to
// announced no --shared and leaves DDS discovery (its lease ran out: it died), a call fails at
// once instead of waiting out its retries (GoneServer).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "cdkf/protocol/announcement.h"
#include "cdkf/protocol/messages.h"
#include "cdkf/protocol/request_kinds.h"
#include "cdkf/protocol/server_probe.h"
#include "cdkf/status.h"
#include "cdkf/transport/dds.h"

namespace cdkf::client {

// Exit codes of the service commands.
enum ExitCode { kExitOk = 0, kExitUsage = 2, kExitNoServer = 3, kExitServerError = 4 };

// The exit code of a failed call: kExitNoServer when no server answered (IoError), else
// kExitServerError (an error reply, or a malformed one).
int ExitCodeOf(const Status& status);

class Session {
 public:
  static Result<std::unique_ptr<Session>> Create(const transport::DdsConfig& config,
                                                 std::chrono::milliseconds timeout, int retries);

  // Sends the request and waits for its reply: IoError when no server answered within the
  // timeout (after the retries), the reply's error (protocol::StatusOfReply) for an error reply.
  Result<transport::Reply> Call(transport::Request request);

  // A typed request and its typed reply; Corruption naming the field for a malformed reply.
  // The reply type is the request's row in the table of request kinds (protocol/request_kinds.h).
  template <typename Request>
  Result<protocol::ReplyOf<Request>> Ask(const Request& request) {
    CDKF_ASSIGN_OR_RETURN(transport::Reply reply, Call(protocol::EncodeRequest(request)));
    return protocol::DecodeReply<protocol::ReplyOf<Request>>(reply);
  }

  // A request whose work outlasts the timeout (EndRun: the run's evaluation, up to the server's
  // --max-eval-seconds): sent once, then waited for as long as the server shows it is alive.
  // Every timeout without the reply, `probe` is asked (e.g. the run's summary); while probes
  // are answered and `still_working` says so, the wait goes on and `on_wait` is told the seconds
  // waited. IoError when neither the reply nor a probe's answer comes within the timeout and
  // its retries (no server), or when `still_working` says no (the message names why).
  template <typename Request, typename Probe>
  Result<protocol::ReplyOf<Request>> AskAwaiting(
      const Request& request, const Probe& probe,
      const std::function<Status(const protocol::ReplyOf<Probe>&)>& still_working,
      const std::function<void(double)>& on_wait) {
    CDKF_ASSIGN_OR_RETURN(transport::Reply reply,
                          CallAwaiting(
                              protocol::EncodeRequest(request), protocol::EncodeRequest(probe),
                              [&](const transport::Reply& r) -> Status {
                                CDKF_ASSIGN_OR_RETURN(
                                    protocol::ReplyOf<Probe> p,
                                    protocol::DecodeReply<protocol::ReplyOf<Probe>>(r));
                                return still_working(p);
                              },
                              on_wait));
    return protocol::DecodeReply<protocol::ReplyOf<Request>>(reply);
  }
  Result<transport::Reply> CallAwaiting(transport::Request request, transport::Request probe,
                                        const std::function<Status(const transport::Reply&)>& ok,
                                        const std::function<void(double)>& on_wait);

  // Once *cancel is true, Stream stops at its next poll (100 ms) and returns IoError
  // "interrupted"; for a SIGINT / SIGTERM handler. Null: never.
  void SetCancel(const std::atomic<bool>* cancel) { cancel_ = cancel; }

  // Streams batches (their batch numbers are used as given) with up to `window` in flight.
  // `on_ack` is called for every acknowledgement as it arrives, with the batches still in flight.
  // Errors as Call's (IoError: a batch was not acknowledged after the retries).
  Status Stream(std::vector<transport::FrameBatch> batches, int window,
                const std::function<void(const protocol::BatchAck&, size_t in_flight)>& on_ack);

  // The server that answered this session, when it announced no --shared (nothing else serves
  // its runs) and has left DDS discovery: it stopped, or died and its DDS lease ran out (10 s by
  // default). nullopt while it is there, when a --shared server answered, or before any answer.
  std::optional<protocol::ServerAnnouncement> GoneServer();

 private:
  Session() = default;
  Status WaitForServer();
  // Probes `servers` until all of them answered, every request reader matched by this session
  // has an answering server, or the timeout passes.
  void VerifyServers(const std::vector<protocol::ServerAnnouncement>& servers);
  // Where servers share a database (cdkf-server --shared): one of those that answered a probe,
  // at random, preferring those not in `tried`; "" when none does (the one server answers).
  std::string PickServer(const std::vector<std::string>& tried);
  // Notes who answered a request of this session (for GoneServer), or a late probe's answer.
  void NoteReply(const transport::Reply& reply, const transport::Sender& from);
  // IoError naming the gone server (GoneServer), checked at most twice a second once `waiting`
  // has passed a second; OK otherwise.
  Status CheckServerGone(std::chrono::steady_clock::duration waiting);

  std::string client_id_;
  int64_t next_request_ = 1;
  std::chrono::milliseconds timeout_{5000};
  int retries_ = 2;
  bool server_seen_ = false;
  std::map<std::string, protocol::ServerAnnouncement> announced_;    // by participant GUID
  std::map<std::string, protocol::ServerAnnouncement> answered_by_;  // announced, answered
  std::chrono::steady_clock::time_point last_gone_check_{};
  std::unique_ptr<protocol::ServerProber> prober_;
  const std::atomic<bool>* cancel_ = nullptr;
  std::mt19937_64 random_;
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<transport::Writer<transport::Request>> requests_;
  std::unique_ptr<transport::Writer<transport::FrameBatch>> batches_;
  std::unique_ptr<transport::Reader<transport::Reply>> replies_;
};

}  // namespace cdkf::client
