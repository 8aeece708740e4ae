// ServerProber: which of the announced servers (announcement.h) are real. Any participant can put
// a server's announcement in its USER_DATA, so an announcement is only a claim; a participant
// counts as the server it announces once a Status request addressed to it
// (protocol::AddressTo) has been answered by a writer of that same participant:
// transport::Sender::participant is the GUID of the participant that wrote a sample, which a
// participant cannot choose (under DDS Security it is authenticated as well). A reply to any
// probe verifies the participant that wrote it (a server without --shared answers every request,
// addressed to it or not).
//
// An answer is remembered per participant GUID for `ttl` and asked for again once half of it has
// passed. A participant that does not answer is asked again after `resend` (three times: a probe
// written before its reader matched is lost), then 2, 4, ... times that, at most kMaxBackoff; at
// most kMaxAsksPerRound probes go out per Ask. So a flood of fake announcements costs a bounded
// number of requests per second, and a participant that disappears from the list passed to Ask is
// forgotten.
//
// The prober owns no DDS entity: the caller passes the request writer and the reply reader to
// probe with (a client its session's; a server a pair of its own). Thread-compatible.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "cdkf/protocol/announcement.h"
#include "cdkf/transport/dds.h"

namespace cdkf::protocol {

class ServerProber {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr size_t kMaxAsksPerRound = 64;
  static constexpr std::chrono::seconds kMaxBackoff{16};

  // `client_id`: the client id of the probes, which their replies carry back (one no other
  // request of the caller uses).
  ServerProber(std::string client_id, std::chrono::milliseconds resend,
               std::chrono::milliseconds ttl);

  // Writes a Status request addressed to each of `servers` that is due: not verified (and not
  // asked within its backoff), or verified more than ttl/2 ago. Participants not among
  // `servers` are forgotten. A failed write is retried at the next due time.
  void Ask(const std::vector<ServerAnnouncement>& servers,
           transport::Writer<transport::Request>& requests, Clock::time_point now);
  // Takes the replies that are there (waiting up to `wait` for the first) and notes them.
  void TakeAnswers(transport::Reader<transport::Reply>& replies, std::chrono::nanoseconds wait);
  // Notes a reply taken by the caller; true when it answers a probe of this prober.
  bool Note(const transport::Reply& reply, const transport::Sender& from, Clock::time_point now);

  // Whether `participant` answered within the last `ttl`.
  bool Verified(const std::string& participant, Clock::time_point now) const;
  // The verified ones of `servers`, in their order; the others go to *unverified if given.
  std::vector<ServerAnnouncement> VerifiedOf(
      const std::vector<ServerAnnouncement>& servers, Clock::time_point now,
      std::vector<ServerAnnouncement>* unverified = nullptr) const;

  const std::string& client_id() const { return client_id_; }

 private:
  struct Entry {
    Clock::time_point verified_until{};  // epoch: never answered
    Clock::time_point answered{};        // the last answer
    Clock::time_point next_ask{};        // epoch: at once
    int unanswered = 0;                  // probes in a row without an answer
  };
  const std::string client_id_;
  const std::chrono::milliseconds resend_;
  const std::chrono::milliseconds ttl_;
  int64_t next_request_ = 1;
  std::map<std::string, Entry> entries_;  // by participant GUID: the servers of the last Ask
};

}  // namespace cdkf::protocol
