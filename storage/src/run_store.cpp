// The storage port's own parts (run_store.h): the run status names every implementation stores.
#include "cdkf/storage/run_store.h"

namespace cdkf::storage {

std::string_view RunStatusName(RunStatus status) {
  switch (status) {
    case RunStatus::kRunning:
      return "running";
    case RunStatus::kComplete:
      return "complete";
    case RunStatus::kFailed:
      return "failed";
    case RunStatus::kInterrupted:
      return "interrupted";
  }
  return "unknown";
}

Result<RunStatus> ParseRunStatus(std::string_view text) {
  for (RunStatus s :
       {RunStatus::kRunning, RunStatus::kComplete, RunStatus::kFailed, RunStatus::kInterrupted}) {
    if (RunStatusName(s) == text) return s;
  }
  return Status::InvalidArgument("unknown run status \"" + std::string(text) + "\"");
}

}  // namespace cdkf::storage
