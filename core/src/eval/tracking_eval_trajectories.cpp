// A pass's counts per ground-truth trajectory (tracking_eval_internal.h).
#include <algorithm>

#include "eval/tracking_eval_internal.h"

namespace cdkf::eval::internal {

void TrajectoryCounts(const Sequence& seq, const std::vector<int>& traj,
                      const std::vector<char>& traj_ignored, Sequence::Counts* c,
                      std::vector<int>* switches) {
  for (size_t k = 0; k + 1 < seq.traj_start.size(); ++k) {
    const int* gtr = traj.data() + seq.traj_start[k];
    const char* ign = traj_ignored.data() + seq.traj_start[k];
    const size_t n = static_cast<size_t>(seq.traj_start[k + 1] - seq.traj_start[k]);
    if (std::all_of(ign, ign + n, [](char v) { return v != 0; })) {
      ++c->ignored_trajectories;
      continue;
    }
    if (std::all_of(gtr, gtr + n, [](int id) { return id == -1; })) {
      ++c->ml;
      continue;
    }
    int last_id = gtr[0];
    int64_t tracked = gtr[0] >= 0 ? 1 : 0;
    size_t f = 0;
    for (f = 1; f < n; ++f) {
      if (ign[f]) {
        last_id = -1;
        continue;
      }
      if (last_id != gtr[f] && last_id != -1 && gtr[f] != -1 && gtr[f - 1] != -1) {
        ++c->ids;
        if (switches) switches->push_back(seq.traj_start[k] + static_cast<int>(f));
      }
      if (f < n - 1 && gtr[f - 1] != gtr[f] && last_id != -1 && gtr[f] != -1 && gtr[f + 1] != -1)
        ++c->frag;
      if (gtr[f] != -1) {
        ++tracked;
        last_id = gtr[f];
      }
    }
    // The last frame: Python's loop variable keeps its last value (n - 1).
    if (n > 1) {
      f = n - 1;
      if (gtr[f - 1] != gtr[f] && last_id != -1 && gtr[f] != -1 && !ign[f]) ++c->frag;
    }
    int64_t n_ign = 0;
    for (size_t i = 0; i < n; ++i) n_ign += ign[i];
    const double ratio = static_cast<double>(tracked) / static_cast<double>(n - n_ign);
    if (ratio > 0.8) {
      ++c->mt;
    } else if (ratio < 0.2) {
      ++c->ml;
    } else {
      ++c->pt;
    }
  }
}

}  // namespace cdkf::eval::internal
