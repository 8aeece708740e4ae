// The stores' shared row mapping: see row_mapping.h.
#include "row_mapping.h"

#include <algorithm>

namespace cdkf::storage::internal {

std::string RunName(int64_t run) { return "run " + std::to_string(run); }

TagMerger::TagMerger(std::vector<RunRow>* runs) {
  for (RunRow& r : *runs) by_id_.push_back(&r);
  std::sort(by_id_.begin(), by_id_.end(),
            [](const RunRow* a, const RunRow* b) { return a->id < b->id; });
}

bool TagMerger::Add(int64_t id, std::string key, std::string value) {
  while (at_ < by_id_.size() && by_id_[at_]->id < id) ++at_;
  if (at_ == by_id_.size()) return false;
  if (by_id_[at_]->id == id) by_id_[at_]->info.tags[std::move(key)] = std::move(value);
  return true;
}

std::string Placeholders(char mark, int first, int n) {
  std::string out;
  for (int k = first; k < first + n; ++k) {
    if (k > first) out += ", ";
    out += mark + std::to_string(k);
  }
  return out;
}

Status ValidateNewRun(const RunInfo& info, const std::string& what) {
  CDKF_RETURN_IF_ERROR(CheckFinite(info.iou, "iou", what));
  return ValidateRunMetadata(info, what);
}

RunMetadataChange InitialMetadata(const RunInfo& info) {
  RunMetadataChange tags;
  tags.set_tags = info.tags;
  return tags;
}

}  // namespace cdkf::storage::internal
