#include "rpc.h"

#include <unistd.h>

#include <algorithm>
#include <map>
#include <random>

#include "cdkf/protocol/announcement.h"

namespace cdkf::client {

int ExitCodeOf(const Status& status) {
  return status.code() == Status::Code::kIoError ? kExitNoServer : kExitServerError;
}

Result<std::unique_ptr<Session>> Session::Create(const transport::DdsConfig& config,
                                                 std::chrono::milliseconds timeout, int retries) {
  auto s = std::unique_ptr<Session>(new Session());
  std::random_device rd;
  char host[64] = "host";
  gethostname(host, sizeof(host) - 1);
  s->client_id_ = std::string(host) + "-" + std::to_string(getpid()) + "-" + std::to_string(rd());
  // A session lasts one command: a server that answered once stays verified for it.
  s->prober_ = std::make_unique<protocol::ServerProber>(
      s->client_id_ + "-probe", std::chrono::milliseconds(100), std::chrono::minutes(10));
  s->random_.seed(rd());
  s->timeout_ = timeout;
  s->retries_ = retries;
  CDKF_ASSIGN_OR_RETURN(transport::Participant p, transport::Participant::Create(config));
  s->participant_ = std::make_unique<transport::Participant>(std::move(p));
  CDKF_ASSIGN_OR_RETURN(auto rq, transport::Writer<transport::Request>::Create(*s->participant_));
  s->requests_ = std::make_unique<transport::Writer<transport::Request>>(std::move(rq));
  CDKF_ASSIGN_OR_RETURN(auto fb,
                        transport::Writer<transport::FrameBatch>::Create(*s->participant_));
  s->batches_ = std::make_unique<transport::Writer<transport::FrameBatch>>(std::move(fb));
  CDKF_ASSIGN_OR_RETURN(auto rp, transport::Reader<transport::Reply>::Create(*s->participant_));
  s->replies_ = std::make_unique<transport::Reader<transport::Reply>>(std::move(rp));
  return s;
}

Status Session::WaitForServer() {
  if (server_seen_) return Status::Ok();
  // The server reads requests and writes replies: both must be matched before a request is sent
  // (VOLATILE samples written before matching are lost).
  // The batch topic too: a batch written before the server's reader matched this writer waits
  // for a heartbeat and a retransmission (100-200 ms on a fresh session's first batch).
  if (!requests_->WaitForReaders(1, timeout_).ok() || !batches_->WaitForReaders(1, timeout_).ok() ||
      !replies_->WaitForWriters(1, timeout_).ok()) {
    return Status::IoError(
        "no cdkf-server answered within " + std::to_string(timeout_.count()) +
        " ms in partition '" + participant_->partition() +
        "' (is it running, on the same DDS domain, partition and configuration? a server with "
        "--client-partitions answers only clients with --identity)");
  }
  // Two servers with different databases on this partition would each answer some requests:
  // runs listed by one are unknown to the other. Refuse rather than print one of them; but only
  // for servers that answered: anyone can announce a server (protocol/server_probe.h).
  if (Result<std::vector<transport::Peer>> peers = participant_->Peers(); peers.ok()) {
    const std::vector<protocol::ServerAnnouncement> servers =
        protocol::ServersOf(*peers, participant_->partition());
    for (const protocol::ServerAnnouncement& s : servers) announced_[s.participant] = s;
    // Every session waits for a server's answer to a probe before its first request: the client
    // sees the server's reply writer match its reader, but not whether that writer has matched
    // the reader yet, and a reply written before then is lost. On a server busy receiving large
    // batches that took seconds; the first request then waited its whole timeout and was sent
    // again. A probe is repeated within 100 ms.
    VerifyServers(servers);
    std::vector<protocol::ServerAnnouncement> unverified;
    const std::vector<protocol::ServerAnnouncement> verified =
        prober_->VerifiedOf(servers, std::chrono::steady_clock::now(), &unverified);
    for (const protocol::ServerAnnouncement& s : verified) {
      if (s.store == verified.front().store) continue;
      std::string ignored;
      if (!unverified.empty()) {
        ignored = "; " + std::to_string(unverified.size()) +
                  " more announcements of a server did not answer and were ignored (the first: " +
                  unverified.front().Describe() + ")";
      }
      return Status::IoError("cdkf-servers with different databases answer in partition '" +
                             participant_->partition() + "': " + verified.front().Describe() +
                             "; and " + s.Describe() +
                             " (the runs of one are unknown to the other: stop one, or start it "
                             "with another --partition)" +
                             ignored);
    }
  }
  server_seen_ = true;
  return Status::Ok();
}

void Session::VerifyServers(const std::vector<protocol::ServerAnnouncement>& servers) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + timeout_;
  for (Clock::time_point now = Clock::now(); now < deadline; now = Clock::now()) {
    prober_->Ask(servers, *requests_, now);
    prober_->TakeAnswers(*replies_, std::chrono::milliseconds(50));
    const size_t verified = prober_->VerifiedOf(servers, Clock::now()).size();
    // A server reads requests: once each matched request reader can be one that answered, the
    // rest are announcements of participants that do not serve this partition.
    if (verified == servers.size() || (verified > 0 && verified >= requests_->MatchedReaders())) {
      return;
    }
  }
}

std::string Session::PickServer(const std::vector<std::string>& tried) {
  Result<std::vector<transport::Peer>> peers = participant_->Peers();
  if (!peers.ok()) return "";
  const auto now = std::chrono::steady_clock::now();
  std::vector<protocol::ServerAnnouncement> announced;
  for (protocol::ServerAnnouncement& s : protocol::ServersOf(*peers, participant_->partition())) {
    if (s.shared) announced.push_back(std::move(s));
  }
  // Servers that joined since (a failover's new holder): asked now, answered in a later call.
  prober_->Ask(announced, *requests_, now);
  std::vector<std::string> shared, untried;
  for (const protocol::ServerAnnouncement& s : prober_->VerifiedOf(announced, now)) {
    shared.push_back(s.participant);
    if (std::find(tried.begin(), tried.end(), s.participant) == tried.end()) {
      untried.push_back(s.participant);
    }
  }
  const std::vector<std::string>& from = untried.empty() ? shared : untried;
  if (from.empty()) return "";
  return from[std::uniform_int_distribution<size_t>(0, from.size() - 1)(random_)];
}

void Session::NoteReply(const transport::Reply& reply, const transport::Sender& from) {
  if (prober_->Note(reply, from, std::chrono::steady_clock::now())) return;
  if (reply.client_id != client_id_ || answered_by_.count(from.participant) > 0) return;
  if (auto it = announced_.find(from.participant); it != announced_.end()) {
    answered_by_.emplace(from.participant, it->second);
  }
}

std::optional<protocol::ServerAnnouncement> Session::GoneServer() {
  if (answered_by_.empty()) return std::nullopt;
  for (const auto& [guid, s] : answered_by_) {
    if (s.shared) return std::nullopt;  // another server of its store may continue
  }
  Result<std::vector<transport::Peer>> peers = participant_->Peers();
  if (!peers.ok()) return std::nullopt;
  for (const transport::Peer& p : *peers) {
    if (answered_by_.count(p.participant) > 0) return std::nullopt;
  }
  // The server restarted on its database: that one continues its runs, once it answered a probe
  // (asked here, answered to a later wait of this session).
  std::vector<protocol::ServerAnnouncement> successors;
  for (protocol::ServerAnnouncement& s : protocol::ServersOf(*peers, participant_->partition())) {
    for (const auto& [guid, gone] : answered_by_) {
      if (s.store != gone.store) continue;
      announced_[s.participant] = s;
      successors.push_back(std::move(s));
      break;
    }
  }
  const auto now = std::chrono::steady_clock::now();
  prober_->Ask(successors, *requests_, now);
  if (!prober_->VerifiedOf(successors, now).empty()) return std::nullopt;
  return answered_by_.begin()->second;
}

Status Session::CheckServerGone(std::chrono::steady_clock::duration waiting) {
  const auto now = std::chrono::steady_clock::now();
  if (waiting < std::chrono::seconds(1) ||
      now - last_gone_check_ < std::chrono::milliseconds(500)) {
    return Status::Ok();
  }
  last_gone_check_ = now;
  if (std::optional<protocol::ServerAnnouncement> gone = GoneServer()) {
    return Status::IoError("cdkf-server (" + gone->Describe() +
                           ") is gone: it left DDS discovery, and it does not share its "
                           "database (--shared), so no other server can answer for it");
  }
  return Status::Ok();
}

Result<transport::Reply> Session::Call(transport::Request request) {
  CDKF_RETURN_IF_ERROR(WaitForServer());
  request.client_id = client_id_;
  request.request_id = next_request_++;
  std::vector<std::string> tried;  // servers asked that did not answer
  for (int attempt = 0; attempt <= retries_; ++attempt) {
    // Servers sharing a database: ask one of them, another one at each retry (one that died
    // stays in discovery for its lease duration).
    if (std::string to = PickServer(tried); !to.empty()) {
      protocol::AddressTo(to, &request);
      tried.push_back(std::move(to));
    }
    if (Status s = requests_->Write(request); !s.ok()) return Status::IoError(s.message());
    const auto sent = std::chrono::steady_clock::now();
    const auto deadline = sent + timeout_;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto now = std::chrono::steady_clock::now();
      CDKF_RETURN_IF_ERROR(CheckServerGone(now - sent));
      auto got = replies_->Take(16, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::min<std::chrono::steady_clock::duration>(
                                            deadline - now, std::chrono::milliseconds(500))));
      if (!got.ok()) break;
      for (size_t i = 0; i < got->samples.size(); ++i) {
        transport::Reply& r = got->samples[i];
        NoteReply(r, got->senders[i]);
        if (r.client_id != client_id_ || r.request_id != request.request_id) continue;
        if (r.code != protocol::kOk) return protocol::StatusOfReply(r);
        return std::move(r);
      }
    }
  }
  return Status::IoError(
      "cdkf-server did not answer request " + std::to_string(request.request_id) + " within " +
      std::to_string(timeout_.count()) + " ms (" + std::to_string(retries_ + 1) + " attempts)");
}

Result<transport::Reply> Session::CallAwaiting(
    transport::Request request, transport::Request probe,
    const std::function<Status(const transport::Reply&)>& ok,
    const std::function<void(double)>& on_wait) {
  CDKF_RETURN_IF_ERROR(WaitForServer());
  using Clock = std::chrono::steady_clock;
  request.client_id = probe.client_id = client_id_;
  request.request_id = next_request_++;
  if (std::string to = PickServer({}); !to.empty()) protocol::AddressTo(to, &request);
  if (Status s = requests_->Write(request); !s.ok()) return Status::IoError(s.message());
  const Clock::time_point sent = Clock::now();
  Clock::time_point next_probe = sent + timeout_;
  Clock::time_point answered = sent;  // the last answer of a probe
  int unanswered = 0;                 // probes in a row without an answer
  int64_t probe_id = -1;              // the probe in flight
  std::vector<std::string> tried;     // servers a probe went to without an answer
  while (true) {
    if (cancel_ != nullptr && cancel_->load()) return Status::IoError("interrupted");
    const Clock::time_point now = Clock::now();
    CDKF_RETURN_IF_ERROR(CheckServerGone(now - answered));
    if (now >= next_probe) {
      if (probe_id >= 0 && ++unanswered > retries_) {
        return Status::IoError("cdkf-server did not answer request " +
                               std::to_string(request.request_id) + " and stopped answering (" +
                               std::to_string(retries_ + 1) + " probes of " +
                               std::to_string(timeout_.count()) + " ms unanswered)");
      }
      probe.request_id = probe_id = next_request_++;
      if (std::string to = PickServer(tried); !to.empty()) {
        protocol::AddressTo(to, &probe);
        tried.push_back(std::move(to));
      }
      if (Status s = requests_->Write(probe); !s.ok()) return Status::IoError(s.message());
      next_probe = now + timeout_;
      if (on_wait) on_wait(std::chrono::duration<double>(now - sent).count());
    }
    auto got = replies_->Take(16, std::chrono::duration_cast<std::chrono::nanoseconds>(std::min(
                                      next_probe - now, std::chrono::nanoseconds(100'000'000))));
    if (!got.ok()) continue;
    for (size_t i = 0; i < got->samples.size(); ++i) {
      transport::Reply& r = got->samples[i];
      NoteReply(r, got->senders[i]);
      if (r.client_id != client_id_) continue;
      if (r.request_id == request.request_id) {
        if (r.code != protocol::kOk) return protocol::StatusOfReply(r);
        return std::move(r);
      }
      if (r.request_id == probe_id) {
        probe_id = -1;
        unanswered = 0;
        answered = Clock::now();
        tried.clear();
        if (r.code != protocol::kOk) return protocol::StatusOfReply(r);
        CDKF_RETURN_IF_ERROR(ok(r));
      }
    }
  }
}

Status Session::Stream(std::vector<transport::FrameBatch> batches, int window,
                       const std::function<void(const protocol::BatchAck&, size_t)>& on_ack) {
  CDKF_RETURN_IF_ERROR(WaitForServer());
  struct InFlight {
    size_t index;
    std::chrono::steady_clock::time_point sent;
    int attempts;
  };
  std::map<int64_t, InFlight> in_flight;  // request id -> batch
  size_t next = 0, done = 0;
  auto acked = std::chrono::steady_clock::now();  // the last acknowledgement
  auto send = [&](size_t i, int attempts) -> Status {
    transport::FrameBatch& b = batches[i];
    b.client_id = client_id_;
    b.request_id = next_request_++;
    if (Status s = batches_->Write(b); !s.ok()) return Status::IoError(s.message());
    in_flight[b.request_id] = {i, std::chrono::steady_clock::now(), attempts};
    return Status::Ok();
  };
  while (done < batches.size()) {
    if (cancel_ != nullptr && cancel_->load()) return Status::IoError("interrupted");
    while (next < batches.size() && static_cast<int>(in_flight.size()) < window) {
      CDKF_RETURN_IF_ERROR(send(next++, 1));
    }
    CDKF_RETURN_IF_ERROR(CheckServerGone(std::chrono::steady_clock::now() - acked));
    auto got = replies_->Take(16, std::chrono::milliseconds(100));
    if (got.ok()) {
      for (size_t i = 0; i < got->samples.size(); ++i) {
        const transport::Reply& r = got->samples[i];
        NoteReply(r, got->senders[i]);
        if (r.client_id != client_id_) continue;
        auto it = in_flight.find(r.request_id);
        if (it == in_flight.end()) continue;  // an ack of a resent copy
        if (r.code != protocol::kOk) return protocol::StatusOfReply(r);
        CDKF_ASSIGN_OR_RETURN(const protocol::BatchAck ack,
                              protocol::DecodeReply<protocol::BatchAck>(r));
        acked = std::chrono::steady_clock::now();
        in_flight.erase(it);
        ++done;
        on_ack(ack, in_flight.size());
      }
    }
    // Resend what was not acknowledged in time (the server commits a batch only once).
    const auto now = std::chrono::steady_clock::now();
    std::vector<std::pair<size_t, int>> resend;
    for (auto it = in_flight.begin(); it != in_flight.end();) {
      if (now - it->second.sent > timeout_) {
        if (it->second.attempts > retries_) {
          return Status::IoError("batch " + std::to_string(batches[it->second.index].batch) +
                                 " was not acknowledged after " + std::to_string(retries_ + 1) +
                                 " attempts");
        }
        resend.push_back({it->second.index, it->second.attempts + 1});
        it = in_flight.erase(it);
      } else {
        ++it;
      }
    }
    for (const auto& [i, attempts] : resend) CDKF_RETURN_IF_ERROR(send(i, attempts));
  }
  return Status::Ok();
}

}  // namespace cdkf::client
