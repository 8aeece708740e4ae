// ReplyWriters: the DDS front end's reply writers, shared or one per client partition, bounded
// per participant and in all.
#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/mutex.h"
#include "cdkf/transport/dds.h"

namespace cdkf::server {

// The writers of replies. Shared: one, in the server's partition, read by every client. With
// client partitions: one per client partition "<base>/<identity>", created when DDS discovery
// shows a reply reader there (a client waits for it before it sends a request), and deleted once
// no reader has been matched for kIdle.
//
// Any participant can make up identities: a writer is charged to the participant whose reader
// made it, and one participant gets at most kMaxPerParticipant (a client has one; later readers
// of that participant in other partitions get none). When all kMaxPartitions are taken, a new
// client partition takes the place of a writer that no reader matched at the last Reap, else of
// the one least recently used (created or written to), so that a new identity is answered.
class ReplyWriters {
 public:
  static constexpr auto kIdle = std::chrono::seconds(30);
  static constexpr size_t kMaxPartitions = 4096;  // a bound for participants that make up names
  static constexpr size_t kMaxPerParticipant = 4;

  ReplyWriters(const transport::Participant* participant, bool per_client,
               std::optional<transport::Writer<transport::Reply>> shared)
      : participant_(participant), per_client_(per_client), shared_(std::move(shared)) {}

  // Writes `r` to the writer of the partition `to` wrote in (the shared one without client
  // partitions); a reply to a partition without a writer is dropped (no reader there).
  void Send(const transport::Reply& r, const transport::Sender& to) EXCLUDES(mu_);

  // Creates a writer for each new client partition among the discovered reply readers.
  void Discovered(const std::vector<transport::Subscription>& readers) EXCLUDES(mu_);

  // Deletes the writers no reader has matched for kIdle.
  void Reap() EXCLUDES(mu_);

 private:
  struct Entry {
    transport::Writer<transport::Reply> writer;
    std::string charged_to;                      // the participant whose reader made it
    std::chrono::steady_clock::time_point seen;  // last discovered or matched reader
    std::chrono::steady_clock::time_point used;  // created or last written to
    bool unmatched;                              // no reader matched at the last Reap
  };
  using Entries = std::map<std::string, Entry>;

  Entries::iterator Erase(Entries::iterator it) REQUIRES(mu_);

  // Makes room for one writer: an unmatched one first, then the least recently used.
  void EvictOne() REQUIRES(mu_);

  const transport::Participant* const participant_;
  const bool per_client_;
  Mutex mu_;
  std::optional<transport::Writer<transport::Reply>> shared_ GUARDED_BY(mu_);
  Entries writers_ GUARDED_BY(mu_);                        // client partition -> its writer
  std::map<std::string, size_t> charged_ GUARDED_BY(mu_);  // participant GUID -> its writers
};

}  // namespace cdkf::server
