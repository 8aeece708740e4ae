#include "run_registry.h"

#include <cstdio>
#include <tuple>

namespace cdkf::server {

std::optional<size_t> ChooseEviction(const std::vector<HeldRun>& runs, const std::string& client,
                                     double evictable_idle_s) {
  if (client.empty()) return std::nullopt;  // in process: no fairness to claim
  std::map<std::string, int> held;
  for (const HeldRun& r : runs) ++held[r.client];
  const int mine = held.count(client) ? held[client] : 0;
  std::optional<size_t> best;
  for (size_t i = 0; i < runs.size(); ++i) {
    const HeldRun& r = runs[i];
    if (r.client.empty() || r.client == client || r.busy) continue;
    // Two more than the asker: after the eviction the holder still has at least as many.
    if (held[r.client] < mine + 2) continue;
    if (r.took_batch && r.idle_s < evictable_idle_s) continue;  // in use
    if (!best) {
      best = i;
      continue;
    }
    const HeldRun& b = runs[*best];
    // The client holding the most first; of its runs the batchless, then the longest idle.
    const auto rank = [&](const HeldRun& x) {
      return std::make_tuple(held[x.client], !x.took_batch, x.idle_s);
    };
    if (rank(r) > rank(b)) best = i;
  }
  return best;
}

Status RunRegistry::CheckRoom(const std::string& what, const std::string& client,
                              std::shared_ptr<RunSession>* evict, std::string* reason) const {
  MutexLock l(&mu_);
  evict->reset();
  int mine = 0;
  if (!client.empty())
    for (const auto& [id, e] : runs_) mine += e.client == client;
  if (!client.empty() && mine >= limits_.max_runs_per_client) {
    return Status::InvalidArgument(
        what + ": this client (its identity, or this process without one) has " +
        std::to_string(mine) + " runs in progress, the limit per client is " +
        std::to_string(limits_.max_runs_per_client) + " (end or abort one first)");
  }
  if (static_cast<int>(runs_.size()) < limits_.max_runs) return Status::Ok();
  std::vector<HeldRun> held;
  std::vector<std::shared_ptr<RunSession>> sessions;
  for (const auto& [id, e] : runs_) {
    HeldRun h;
    h.run = id;
    h.client = e.client;
    if (std::optional<RunSession::Activity> a = e.run->CurrentActivity()) {
      h.idle_s = a->idle_s;
      h.took_batch = a->took_batch;
    } else {
      h.busy = true;
    }
    held.push_back(std::move(h));
    sessions.push_back(e.run);
  }
  const double evictable_s = std::chrono::duration<double>(limits_.evictable_idle).count();
  if (std::optional<size_t> victim = ChooseEviction(held, client, evictable_s)) {
    const HeldRun& v = held[*victim];
    int theirs = 0;
    for (const HeldRun& h : held) theirs += h.client == v.client;
    char idle[32];
    std::snprintf(idle, sizeof idle, "%.0f", v.idle_s);
    *evict = sessions[*victim];
    *reason = "abandoned: evicted: the server was at its limit of " +
              std::to_string(limits_.max_runs) +
              " runs in progress (--max-runs), its client held " + std::to_string(theirs) +
              " of them, the most, and a client holding " + std::to_string(mine) +
              " needed a slot; this run " +
              (v.took_batch ? "was idle for " + std::string(idle) + " s"
                            : "had taken no batch in " + std::string(idle) + " s");
    return Status::Ok();
  }
  return Status::InvalidArgument(
      what + ": " + std::to_string(runs_.size()) + " runs are in progress, the limit is " +
      std::to_string(limits_.max_runs) +
      " (no client holding more runs than this one has an idle run to give up; retry later)");
}

void RunRegistry::Put(std::shared_ptr<RunSession> run, const std::string& client) {
  MutexLock l(&mu_);
  const int64_t id = run->id();
  runs_[id] = Entry{std::move(run), client};
  ended_.erase(id);  // resumed: in progress again
}

Result<std::shared_ptr<RunSession>> RunRegistry::Find(int64_t run) const {
  MutexLock l(&mu_);
  auto it = runs_.find(run);
  if (it != runs_.end()) return it->second.run;
  std::string why = "run " + std::to_string(run) + " is not in progress on this server";
  if (auto e = ended_.find(run); e != ended_.end()) why += ": the server ended it: " + e->second;
  return Status::NotFound(why);
}

std::shared_ptr<RunSession> RunRegistry::Lookup(int64_t run) const {
  MutexLock l(&mu_);
  auto it = runs_.find(run);
  return it == runs_.end() ? nullptr : it->second.run;
}

void RunRegistry::Remove(int64_t run, const RunSession* which) {
  MutexLock l(&mu_);
  auto it = runs_.find(run);
  if (it != runs_.end() && it->second.run.get() == which) runs_.erase(it);
}

void RunRegistry::RecordEnded(int64_t run, const std::string& why) {
  MutexLock l(&mu_);
  if (ended_.emplace(run, why).second) {
    ended_order_.push_back(run);
  } else {
    ended_[run] = why;
  }
  while (ended_order_.size() > kEndedMemory) {
    ended_.erase(ended_order_.front());
    ended_order_.pop_front();
  }
}

std::vector<int64_t> RunRegistry::Ids() const {
  MutexLock l(&mu_);
  std::vector<int64_t> ids;
  for (const auto& [id, run] : runs_) ids.push_back(id);
  return ids;
}

std::vector<RunRegistry::Idle> RunRegistry::IdleRuns(
    std::chrono::steady_clock::duration max_idle,
    std::chrono::steady_clock::duration batchless) const {
  const double max_s = std::chrono::duration<double>(max_idle).count();
  const double batchless_s = std::chrono::duration<double>(batchless).count();
  MutexLock l(&mu_);
  std::vector<Idle> idle;
  for (const auto& [id, e] : runs_) {
    const std::optional<RunSession::Activity> a = e.run->CurrentActivity();
    if (!a) continue;  // busy: not idle
    if (a->idle_s > max_s || (!a->took_batch && a->idle_s > batchless_s)) {
      idle.push_back(Idle{e.run, a->idle_s, a->took_batch});
    }
  }
  return idle;
}

}  // namespace cdkf::server
