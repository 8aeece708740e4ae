#include "cdkf/protocol/server_probe.h"

#include <algorithm>
#include <set>
#include <utility>

#include "cdkf/protocol/messages.h"

namespace cdkf::protocol {

ServerProber::ServerProber(std::string client_id, std::chrono::milliseconds resend,
                           std::chrono::milliseconds ttl)
    : client_id_(std::move(client_id)), resend_(resend), ttl_(ttl) {}

void ServerProber::Ask(const std::vector<ServerAnnouncement>& servers,
                       transport::Writer<transport::Request>& requests, Clock::time_point now) {
  std::set<std::string> listed;
  for (const ServerAnnouncement& s : servers) listed.insert(s.participant);
  for (auto it = entries_.begin(); it != entries_.end();) {
    it = listed.count(it->first) == 0 ? entries_.erase(it) : std::next(it);
  }
  size_t asked = 0;
  for (const ServerAnnouncement& s : servers) {
    if (asked >= kMaxAsksPerRound) break;
    if (s.participant.empty()) continue;
    Entry& e = entries_[s.participant];
    const bool fresh = e.verified_until > now && now - e.answered < ttl_ / 2;
    if (fresh || now < e.next_ask) continue;
    transport::Request probe = EncodeRequest(StatusRequest{});
    AddressTo(s.participant, &probe);
    probe.client_id = client_id_;
    probe.request_id = next_request_++;
    ++asked;
    if (!requests.Write(probe).ok()) {
      e.next_ask = now + resend_;
      continue;
    }
    // Doubles with every probe in a row that goes unanswered; an answer resets it (Note).
    // (A probe written before the other's reader matched this writer is lost: the first three
    // go out at `resend`.)
    const auto backoff = std::min<std::chrono::milliseconds>(
        resend_ * (int64_t{1} << std::clamp(e.unanswered - 2, 0, 16)),
        std::chrono::duration_cast<std::chrono::milliseconds>(kMaxBackoff));
    e.next_ask = now + backoff;
    ++e.unanswered;
  }
}

void ServerProber::TakeAnswers(transport::Reader<transport::Reply>& replies,
                               std::chrono::nanoseconds wait) {
  // Bounded: a reader in a busy partition also holds the replies to everyone else. 16 at a time,
  // as every other Take of a reply reader: Cyclone DDS 0.10 fills the sample array of a Take to
  // the size of the reader's cached loan, which an earlier, larger Take set.
  for (int round = 0; round < 4096; ++round) {
    Result<transport::TakeResult<transport::Reply>> got =
        replies.Take(16, round == 0 ? wait : std::chrono::nanoseconds(0));
    if (!got.ok() || got->samples.empty()) return;
    const Clock::time_point now = Clock::now();
    for (size_t i = 0; i < got->samples.size(); ++i) Note(got->samples[i], got->senders[i], now);
  }
}

bool ServerProber::Note(const transport::Reply& reply, const transport::Sender& from,
                        Clock::time_point now) {
  if (reply.client_id != client_id_) return false;
  if (reply.code != kOk || reply.request_id <= 0 || reply.request_id >= next_request_) {
    return true;
  }
  if (auto it = entries_.find(from.participant); it != entries_.end()) {
    it->second.verified_until = now + ttl_;
    it->second.answered = now;
    it->second.unanswered = 0;
    it->second.next_ask = now + ttl_ / 2;
  }
  return true;
}

bool ServerProber::Verified(const std::string& participant, Clock::time_point now) const {
  const auto it = entries_.find(participant);
  return it != entries_.end() && it->second.verified_until > now;
}

std::vector<ServerAnnouncement> ServerProber::VerifiedOf(
    const std::vector<ServerAnnouncement>& servers, Clock::time_point now,
    std::vector<ServerAnnouncement>* unverified) const {
  std::vector<ServerAnnouncement> out;
  for (const ServerAnnouncement& s : servers) {
    if (Verified(s.participant, now)) {
      out.push_back(s);
    } else if (unverified != nullptr) {
      unverified->push_back(s);
    }
  }
  return out;
}

}  // namespace cdkf::protocol
