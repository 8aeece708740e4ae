#include "run_registry.h"

namespace cdkf::server {

Status RunRegistry::CheckRoom(const std::string& what, const std::string& client) const {
  MutexLock l(&mu_);
  if (static_cast<int>(runs_.size()) >= max_runs_) {
    return Status::InvalidArgument(what + ": " + std::to_string(runs_.size()) +
                                   " runs are in progress, the limit is " +
                                   std::to_string(max_runs_));
  }
  if (client.empty()) return Status::Ok();
  int mine = 0;
  for (const auto& [id, e] : runs_) mine += e.client == client;
  if (mine < max_runs_per_client_) return Status::Ok();
  return Status::InvalidArgument(
      what + ": this client (its identity, or this process without one) has " +
      std::to_string(mine) + " runs in progress, the limit per client is " +
      std::to_string(max_runs_per_client_) + " (end or abort one first)");
}

void RunRegistry::Put(std::shared_ptr<RunSession> run, const std::string& client) {
  MutexLock l(&mu_);
  const int64_t id = run->id();
  runs_[id] = Entry{std::move(run), client};
}

Result<std::shared_ptr<RunSession>> RunRegistry::Find(int64_t run) const {
  std::shared_ptr<RunSession> s = Lookup(run);
  if (!s)
    return Status::NotFound("run " + std::to_string(run) + " is not in progress on this server");
  return s;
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

std::vector<int64_t> RunRegistry::Ids() const {
  MutexLock l(&mu_);
  std::vector<int64_t> ids;
  for (const auto& [id, run] : runs_) ids.push_back(id);
  return ids;
}

std::vector<std::pair<std::shared_ptr<RunSession>, double>> RunRegistry::Idle(
    std::chrono::steady_clock::duration max_idle) const {
  MutexLock l(&mu_);
  std::vector<std::pair<std::shared_ptr<RunSession>, double>> idle;
  for (const auto& [id, e] : runs_) {
    double idle_s = 0;
    if (e.run->IdleFor(max_idle, &idle_s)) idle.emplace_back(e.run, idle_s);
  }
  return idle;
}

}  // namespace cdkf::server
