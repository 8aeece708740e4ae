#include "reply_writers.h"

#include <algorithm>

namespace cdkf::server {

using transport::Reply;
using Clock = std::chrono::steady_clock;

void ReplyWriters::Send(const Reply& r, const transport::Sender& to) {
  MutexLock l(&mu_);
  if (!per_client_) {
    (void)shared_->Write(r);  // a client that went away is not the server's problem
    return;
  }
  if (auto it = writers_.find(to.partition); it != writers_.end()) {
    it->second.used = Clock::now();
    (void)it->second.writer.Write(r);
  }
}

void ReplyWriters::Discovered(const std::vector<transport::Subscription>& readers) {
  if (!per_client_) return;
  const auto now = Clock::now();
  for (const transport::Subscription& s : readers) {
    if (s.topic != transport::DefaultTopicName<Reply>()) continue;
    for (const std::string& partition : s.partitions) {
      if (transport::IdentityOfPartition(participant_->partition(), partition).empty()) continue;
      MutexLock l(&mu_);
      if (auto it = writers_.find(partition); it != writers_.end()) {
        it->second.seen = now;  // a new reader: keep it from being reaped before it matches
        continue;
      }
      if (auto n = charged_.find(s.participant);
          n != charged_.end() && n->second >= kMaxPerParticipant) {
        continue;
      }
      if (writers_.size() >= kMaxPartitions) EvictOne();
      Result<transport::Writer<Reply>> w =
          transport::Writer<Reply>::Create(*participant_, "", partition);
      if (!w.ok()) continue;
      writers_.emplace(partition, Entry{std::move(*w), s.participant, now, now, false});
      ++charged_[s.participant];
    }
  }
}

void ReplyWriters::Reap() {
  if (!per_client_) return;
  const auto now = Clock::now();
  MutexLock l(&mu_);
  for (auto it = writers_.begin(); it != writers_.end();) {
    it->second.unmatched = it->second.writer.MatchedReaders() == 0;
    if (!it->second.unmatched) it->second.seen = now;
    it = now - it->second.seen > kIdle ? Erase(it) : std::next(it);
  }
}

ReplyWriters::Entries::iterator ReplyWriters::Erase(Entries::iterator it) {
  if (auto n = charged_.find(it->second.charged_to); n != charged_.end() && --n->second == 0) {
    charged_.erase(n);
  }
  return writers_.erase(it);
}

void ReplyWriters::EvictOne() {
  if (writers_.empty()) return;
  auto victim =
      std::min_element(writers_.begin(), writers_.end(), [](const auto& a, const auto& b) {
        if (a.second.unmatched != b.second.unmatched) return a.second.unmatched;
        return a.second.used < b.second.used;
      });
  Erase(victim);
}

}  // namespace cdkf::server
