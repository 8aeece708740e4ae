// The marks of the evaluation's final pass (tracking_eval_internal.h).
#include "eval/tracking_eval_internal.h"

namespace cdkf::eval::internal {

std::vector<SequenceMarks> MarksOfLastPass(Prepared& p, const std::vector<SequenceData>& input,
                                           const EvalOptions& options) {
  std::vector<SequenceMarks> out(input.size());
  FrameScratch scratch;
  std::vector<char> alive;
  std::vector<int> traj, switches;
  std::vector<char> traj_ignored;
  for (size_t s = 0; s < input.size(); ++s) {
    const SequenceData& in = input[s];
    Sequence& seq = p.sequences[s];
    SequenceMarks& m = out[s];
    m.results.assign(in.results.size(), BoxMark::kNotEvaluated);
    m.matched_gt.assign(in.results.size(), -1);
    m.id_switch.assign(in.results.size(), 0);
    m.ground_truth.assign(in.ground_truth.size(), BoxMark::kNotEvaluated);
    m.matched_track.assign(in.ground_truth.size(), -1);
    auto result_index = [&](int box) {
      return static_cast<size_t>(seq.boxes[box].obj - in.results.data());
    };
    auto gt_index = [&](const TrackingObject* o) {
      return static_cast<size_t>(o - in.ground_truth.data());
    };
    traj.assign(seq.traj_start.back(), -1);
    traj_ignored.assign(seq.traj_start.back(), 0);
    std::vector<int> box_at(seq.traj_start.back(), -1);  // flat gt position -> matched box
    std::vector<const TrackingObject*> gt_at(seq.traj_start.back(), nullptr);
    for (Frame& f : seq.frames) {
      for (size_t r = 0; r < f.gt.size(); ++r) gt_at[f.gt_pos[r]] = f.gt[r];
      if (f.empty()) continue;
      alive.assign(f.trackers.size(), 0);
      for (size_t k = 0; k < f.trackers.size(); ++k) {
        const bool survives = !seq.deleted[seq.boxes[f.trackers[k]].track];
        alive[k] = survives ? 1 : 0;
        if (!survives) m.results[result_index(f.trackers[k])] = BoxMark::kBelowThreshold;
      }
      ComputeFrame(seq, f, alive, options, nullptr, &scratch);
      f.cache->alive = alive;
      std::vector<char> matched_col(scratch.t.size(), 0);
      for (size_t r = 0; r < f.gt.size(); ++r) {
        const bool ignored = f.gt_ignored[r] != 0;
        const int col = scratch.gt_col[r];
        const size_t g = gt_index(f.gt[r]);
        traj[f.gt_pos[r]] = col >= 0 ? seq.boxes[f.trackers[scratch.t[col]]].track_id : -1;
        traj_ignored[f.gt_pos[r]] = ignored ? 1 : 0;
        if (col < 0) {
          m.ground_truth[g] = ignored ? BoxMark::kIgnored : BoxMark::kMissed;
          continue;
        }
        matched_col[col] = 1;
        const int box = f.trackers[scratch.t[col]];
        box_at[f.gt_pos[r]] = box;
        m.ground_truth[g] = ignored ? BoxMark::kIgnored : BoxMark::kTruePositive;
        m.matched_track[g] = seq.boxes[box].track_id;
        m.results[result_index(box)] = ignored ? BoxMark::kIgnored : BoxMark::kTruePositive;
        m.matched_gt[result_index(box)] = f.gt[r]->track_id;
      }
      for (size_t col = 0; col < scratch.t.size(); ++col) {
        if (matched_col[col]) continue;
        m.results[result_index(f.trackers[scratch.t[col]])] =
            scratch.ignored_col[col] ? BoxMark::kIgnored : BoxMark::kFalsePositive;
      }
    }
    Sequence::Counts counts;
    switches.clear();
    TrajectoryCounts(seq, traj, traj_ignored, &counts, &switches);
    for (int pos : switches) m.id_switch[result_index(box_at[pos])] = 1;
  }
  return out;
}

}  // namespace cdkf::eval::internal
