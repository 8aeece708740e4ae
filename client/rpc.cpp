#include "rpc.h"

#include "cdkf/protocol/announcement.h"

#include <unistd.h>

#include <algorithm>
#include <map>
#include <random>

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
  // runs listed by one are unknown to the other. Refuse rather than print one of them.
  if (Result<std::vector<transport::Peer>> peers = participant_->Peers(); peers.ok()) {
    const std::vector<protocol::ServerAnnouncement> servers =
        protocol::ServersOf(*peers, participant_->partition());
    for (const protocol::ServerAnnouncement& s : servers) {
      if (s.store == servers.front().store) continue;
      return Status::IoError("cdkf-servers with different databases answer in partition '" +
                             participant_->partition() + "': " + servers.front().Describe() +
                             "; and " + s.Describe() +
                             " (the runs of one are unknown to the other: stop one, or start it "
                             "with another --partition)");
    }
  }
  server_seen_ = true;
  return Status::Ok();
}

std::string Session::PickServer(const std::vector<std::string>& tried) {
  Result<std::vector<transport::Peer>> peers = participant_->Peers();
  if (!peers.ok()) return "";
  std::vector<std::string> shared, untried;
  for (const protocol::ServerAnnouncement& s :
       protocol::ServersOf(*peers, participant_->partition())) {
    if (!s.shared) continue;
    shared.push_back(s.participant);
    if (std::find(tried.begin(), tried.end(), s.participant) == tried.end()) {
      untried.push_back(s.participant);
    }
  }
  const std::vector<std::string>& from = untried.empty() ? shared : untried;
  if (from.empty()) return "";
  return from[std::uniform_int_distribution<size_t>(0, from.size() - 1)(random_)];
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
    const auto deadline = std::chrono::steady_clock::now() + timeout_;
    while (std::chrono::steady_clock::now() < deadline) {
      auto got = replies_->Take(16, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        deadline - std::chrono::steady_clock::now()));
      if (!got.ok()) break;
      for (transport::Reply& r : got->samples) {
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
  int unanswered = 0;                  // probes in a row without an answer
  int64_t probe_id = -1;               // the probe in flight
  std::vector<std::string> tried;      // servers a probe went to without an answer
  while (true) {
    if (cancel_ != nullptr && cancel_->load()) return Status::IoError("interrupted");
    const Clock::time_point now = Clock::now();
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
    auto got = replies_->Take(16, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                      std::min(next_probe - now, std::chrono::nanoseconds(
                                                                     100'000'000))));
    if (!got.ok()) continue;
    for (transport::Reply& r : got->samples) {
      if (r.client_id != client_id_) continue;
      if (r.request_id == request.request_id) {
        if (r.code != protocol::kOk) return protocol::StatusOfReply(r);
        return std::move(r);
      }
      if (r.request_id == probe_id) {
        probe_id = -1;
        unanswered = 0;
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
    auto got = replies_->Take(16, std::chrono::milliseconds(100));
    if (got.ok()) {
      for (const transport::Reply& r : got->samples) {
        if (r.client_id != client_id_) continue;
        auto it = in_flight.find(r.request_id);
        if (it == in_flight.end()) continue;  // an ack of a resent copy
        if (r.code != protocol::kOk) return protocol::StatusOfReply(r);
        CDKF_ASSIGN_OR_RETURN(const protocol::BatchAck ack,
                              protocol::DecodeReply<protocol::BatchAck>(r));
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
