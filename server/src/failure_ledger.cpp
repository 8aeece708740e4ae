#include "failure_ledger.h"

namespace cdkf::server {

void FailureLedger::Add(int64_t run, std::string evaluation_json) {
  MutexLock l(&mu_);
  pending_[run] = std::move(evaluation_json);
}

Status FailureLedger::Record(int64_t run, SharedStore& store) {
  MutexLock l(&mu_);
  auto it = pending_.find(run);
  if (it == pending_.end()) return Status::Ok();
  Status s = store.With([&](storage::RunStore& st) {
    return st.FinishRun(run, storage::RunStatus::kFailed, it->second);
  });
  // Stored, or no longer running (aborted since, say): nothing left to store.
  if (s.ok() || s.code() == Status::Code::kInvalidArgument || s.code() == Status::Code::kNotFound) {
    pending_.erase(it);
    return Status::Ok();
  }
  return s;
}

std::optional<std::string> FailureLedger::Find(int64_t run) const {
  MutexLock l(&mu_);
  auto it = pending_.find(run);
  if (it == pending_.end()) return std::nullopt;
  return it->second;
}

bool FailureLedger::empty() const {
  MutexLock l(&mu_);
  return pending_.empty();
}

std::vector<int64_t> FailureLedger::Runs() const {
  MutexLock l(&mu_);
  std::vector<int64_t> runs;
  for (const auto& [id, evaluation] : pending_) runs.push_back(id);
  return runs;
}

}  // namespace cdkf::server
