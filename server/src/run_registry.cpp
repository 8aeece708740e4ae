#include "run_registry.h"

namespace cdkf::server {

Status RunRegistry::CheckRoom(const std::string& what) const {
  MutexLock l(&mu_);
  if (static_cast<int>(runs_.size()) < max_runs_) return Status::Ok();
  return Status::InvalidArgument(what + ": " + std::to_string(runs_.size()) +
                                 " runs are in progress, the limit is " +
                                 std::to_string(max_runs_));
}

void RunRegistry::Put(std::shared_ptr<RunSession> run) {
  MutexLock l(&mu_);
  const int64_t id = run->id();
  runs_[id] = std::move(run);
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
  return it == runs_.end() ? nullptr : it->second;
}

void RunRegistry::Remove(int64_t run, const RunSession* which) {
  MutexLock l(&mu_);
  auto it = runs_.find(run);
  if (it != runs_.end() && it->second.get() == which) runs_.erase(it);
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
  for (const auto& [id, run] : runs_) {
    double idle_s = 0;
    if (run->IdleFor(max_idle, &idle_s)) idle.emplace_back(run, idle_s);
  }
  return idle;
}

}  // namespace cdkf::server
