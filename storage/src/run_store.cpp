// The storage port's own parts (run_store.h): the run status names every implementation stores.
#include "cdkf/storage/run_store.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <optional>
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
  const std::pair<const char*, int> counts[] = {
      {"detections", f.detections}, {"fused", f.fused}, {"tracks", f.tracks}};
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

namespace {

// The first control character of `text` (a byte below 0x20 or DEL) other than those allowed.
std::optional<size_t> ControlAt(const std::string& text, bool newlines) {
  for (size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if ((c < 0x20 || c == 0x7f) && !(newlines && (c == '\n' || c == '\t'))) return i;
  }
  return std::nullopt;
}

}  // namespace

Status ValidateTag(const std::string& key, const std::string& value, const std::string& what) {
  const std::string at =
      what + ": tag " + (key.size() <= kMaxTagKeyBytes ? key : key.substr(0, 64) + "...");
  if (key.empty()) return Status::InvalidArgument(what + ": a tag key is empty");
  if (key.size() > kMaxTagKeyBytes) {
    return Status::InvalidArgument(at + ": the key is longer than " +
                                   std::to_string(kMaxTagKeyBytes) + " bytes");
  }
  for (size_t i = 0; i < key.size(); ++i) {
    const char c = key[i];
    const bool alnum = std::isalnum(static_cast<unsigned char>(c)) != 0;
    if (!alnum && (i == 0 || (c != '_' && c != '.' && c != '-'))) {
      return Status::InvalidArgument(
          at + ": a key is letters, digits and _ . - (starting with a letter or digit)");
    }
  }
  if (value.size() > kMaxTagValueBytes) {
    return Status::InvalidArgument(at + ": the value is longer than " +
                                   std::to_string(kMaxTagValueBytes) + " bytes");
  }
  if (std::optional<size_t> i = ControlAt(value, false)) {
    return Status::InvalidArgument(at + ": the value has a control character at byte " +
                                   std::to_string(*i));
  }
  return Status::Ok();
}

Status ValidateNote(const std::string& note, const std::string& what) {
  if (note.size() > kMaxNoteBytes) {
    return Status::InvalidArgument(what + ": the note is longer than " +
                                   std::to_string(kMaxNoteBytes) + " bytes");
  }
  if (std::optional<size_t> i = ControlAt(note, true)) {
    return Status::InvalidArgument(what + ": the note has a control character at byte " +
                                   std::to_string(*i));
  }
  return Status::Ok();
}

Status ValidateRunMetadata(const RunInfo& info, const std::string& what) {
  if (info.tags.size() > kMaxTagsPerRun) {
    return Status::InvalidArgument(what + ": " + std::to_string(info.tags.size()) +
                                   " tags, more than " + std::to_string(kMaxTagsPerRun));
  }
  for (const auto& [key, value] : info.tags) CDKF_RETURN_IF_ERROR(ValidateTag(key, value, what));
  CDKF_RETURN_IF_ERROR(ValidateNote(info.note, what));
  if (info.agents_json.size() > kMaxAgentsJsonBytes) {
    return Status::InvalidArgument(what + ": agents: " + std::to_string(info.agents_json.size()) +
                                   " bytes, the limit is " + std::to_string(kMaxAgentsJsonBytes));
  }
  for (const auto& [field, text] :
       {std::pair<const char*, const std::string&>{"client_version", info.client_version},
        {"source_commit", info.source_commit}}) {
    if (text.size() > 256 || ControlAt(text, false)) {
      return Status::InvalidArgument(what + ": " + field +
                                     " is longer than 256 bytes or has a control character");
    }
  }
  return Status::Ok();
}

Status ValidateChange(const RunMetadataChange& change, const std::string& what) {
  for (const auto& [key, value] : change.set_tags) {
    CDKF_RETURN_IF_ERROR(ValidateTag(key, value, what));
  }
  for (const std::string& key : change.remove_tags) {
    CDKF_RETURN_IF_ERROR(ValidateTag(key, "", what));
  }
  if (change.note) CDKF_RETURN_IF_ERROR(ValidateNote(*change.note, what));
  return Status::Ok();
}

Result<std::vector<TrackRow>> GetTracksOrWhy(RunStore& s, int64_t run, const std::string& sequence,
                                             std::optional<int> frame) {
  CDKF_ASSIGN_OR_RETURN(std::vector<TrackRow> tracks, s.GetTracks(run, sequence, frame));
  if (!tracks.empty()) return tracks;
  // No track: a sequence or frame the run does not have is an error naming what it has; a
  // frame it has without any track is an empty answer.
  CDKF_ASSIGN_OR_RETURN(std::vector<std::string> sequences, s.GetSequences(run));
  const std::string of_run = "run " + std::to_string(run);
  if (std::find(sequences.begin(), sequences.end(), sequence) == sequences.end()) {
    if (sequences.empty()) {
      return Status::NotFound(of_run + " has no sequence '" + sequence + "': it has no frame");
    }
    std::string names;
    for (size_t i = 0; i < sequences.size() && i < 20; ++i)
      names += (i == 0 ? "" : ", ") + sequences[i];
    if (sequences.size() > 20) names += ", ... (" + std::to_string(sequences.size()) + ")";
    return Status::NotFound(of_run + " has no sequence '" + sequence + "'; it has " + names);
  }
  if (frame) {
    CDKF_ASSIGN_OR_RETURN(std::vector<FrameRow> frames, s.GetFrames(run, sequence));
    const bool has = std::any_of(frames.begin(), frames.end(),
                                 [&](const FrameRow& f) { return f.frame == *frame; });
    if (!has) {
      return Status::NotFound(of_run + " sequence " + sequence + " has no frame " +
                              std::to_string(*frame) + "; it has " + std::to_string(frames.size()) +
                              " frames, " + std::to_string(frames.front().frame) + " to " +
                              std::to_string(frames.back().frame));
    }
  }
  return tracks;
}

Result<std::vector<FrameInput>> InputsOfSequence(const std::vector<StoredBatch>& batches,
                                                 int64_t run, const std::string& sequence,
                                                 int first, int max_frames, int* next) {
  std::vector<FrameInput> frames;
  bool any = false;
  for (const StoredBatch& b : batches) {
    if (!b.has_input && b.frames > 0) {
      return Status::InvalidArgument("run " + std::to_string(run) + "'s batch " +
                                     std::to_string(b.batch) +
                                     " was stored without its input frames");
    }
    for (const FrameInput& f : b.input) {
      if (f.sequence != sequence) continue;
      any = true;
      if (f.frame >= first) frames.push_back(f);
    }
  }
  if (!any) {
    return Status::NotFound("run " + std::to_string(run) + " has no stored frames of sequence '" +
                            sequence + "'");
  }
  std::stable_sort(frames.begin(), frames.end(),
                   [](const FrameInput& a, const FrameInput& b) { return a.frame < b.frame; });
  *next = -1;
  if (frames.size() > static_cast<size_t>(max_frames)) {
    *next = frames[static_cast<size_t>(max_frames)].frame;
    frames.resize(static_cast<size_t>(max_frames));
  }
  return frames;
}

}  // namespace cdkf::storage
