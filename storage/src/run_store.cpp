// The storage port's own parts (run_store.h): the run status names every implementation stores.
#include "cdkf/storage/run_store.h"

#include <cmath>
#include <set>
#include <utility>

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
  const std::pair<const char*, int> counts[] = {{"detections", f.detections},
                                                {"fused", f.fused},
                                                {"tracks", f.tracks}};
  for (const auto& [field, v] : counts) {
    if (v < 0) {
      return Status::InvalidArgument(what + ": " + field + " is " + std::to_string(v) +
                                     ", not a count");
    }
  }
  // Only -1 means "no ground truth" (stored as NULL); a count is never below it.
  const std::pair<const char*, int> scored[] = {
      {"tp", f.tp}, {"fp", f.fp}, {"fn", f.fn}, {"ids", f.ids}};
  for (const auto& [field, v] : scored) {
    if (v < -1) {
      return Status::InvalidArgument(what + ": " + field + " is " + std::to_string(v) +
                                     ", neither a count nor -1 (no ground truth)");
    }
  }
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

Status ValidateBatch(const std::vector<FrameRow>& frames, const std::string& what) {
  std::set<std::pair<std::string_view, int>> seen;
  std::set<int> ids;
  for (const FrameRow& f : frames) {
    const std::string at = what + ": frame " + f.sequence + "/" + std::to_string(f.frame);
    CDKF_RETURN_IF_ERROR(ValidateFrameRow(f, at));
    if (!seen.emplace(f.sequence, f.frame).second) {
      return Status::InvalidArgument(at + ": comes twice in the batch");
    }
    ids.clear();
    for (const TrackRow& t : f.track_rows) {
      if (!ids.insert(t.track_id).second) {
        return Status::InvalidArgument(at + " track " + std::to_string(t.track_id) +
                                       ": comes twice in the frame");
      }
    }
  }
  return Status::Ok();
}

}  // namespace cdkf::storage
