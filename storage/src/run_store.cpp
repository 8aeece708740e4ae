// The storage port's own parts (run_store.h): the run status names every implementation stores.
#include "cdkf/storage/run_store.h"

#include <cmath>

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

Status CheckFinite(double v, const char* field, const std::string& what) {
  if (std::isfinite(v)) return Status::Ok();
  return Status::InvalidArgument(what + ": " + field + " is not finite (" + std::to_string(v) +
                                 ")");
}

Status ValidateFrameRow(const FrameRow& f, const std::string& what) {
  CDKF_RETURN_IF_ERROR(CheckFinite(f.processing_ms, "processing_ms", what));
  for (const TrackRow& t : f.track_rows) {
    const std::string where = what + " track " + std::to_string(t.track_id);
    if (t.sequence != f.sequence || t.frame != f.frame) {
      return Status::InvalidArgument(where + ": belongs to " + t.sequence + "/" +
                                     std::to_string(t.frame) + ", not to its frame row");
    }
    const Box3D& b = t.box;
    CDKF_RETURN_IF_ERROR(CheckFinite(b.x, "x", where));
    CDKF_RETURN_IF_ERROR(CheckFinite(b.y, "y", where));
    CDKF_RETURN_IF_ERROR(CheckFinite(b.z, "z", where));
    CDKF_RETURN_IF_ERROR(CheckFinite(b.l, "l", where));
    CDKF_RETURN_IF_ERROR(CheckFinite(b.w, "w", where));
    CDKF_RETURN_IF_ERROR(CheckFinite(b.h, "h", where));
    CDKF_RETURN_IF_ERROR(CheckFinite(b.yaw, "yaw", where));
    CDKF_RETURN_IF_ERROR(CheckFinite(t.score, "score", where));
  }
  return Status::Ok();
}

}  // namespace cdkf::storage
