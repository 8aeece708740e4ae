#include "cdkf/eval/coverage.h"

#include <algorithm>
#include <string>

#include "cdkf/geometry/iou.h"

namespace cdkf::eval {

namespace {

// False only when the footprints' circumscribed circles are apart, so that the boxes cannot
// overlap and their IoU is 0: skipping those pairs changes no result.
bool MayOverlap(const PreparedBox& a, const PreparedBox& b) {
  const double dx = a.box.x - b.box.x, dz = a.box.z - b.box.z;
  const double reach = a.bev_radius + b.bev_radius;
  return !(dx * dx + dz * dz > reach * reach);
}

}  // namespace

Result<CoverageSummary> EvaluateCoverage(const std::vector<SequenceData>& sequences,
                                         const EvalOptions& options) {
  CDKF_RETURN_IF_ERROR(CheckEvalOptions(options));
  const ObjectRules rules(options);
  const double max_cost = 1 - options.min_iou;  // the evaluator's match test on 1 - IoU3D
  CoverageSummary out;
  double best_iou_sum = 0;
  std::vector<std::vector<PreparedBox>> results_of_frame;  // one sequence's, by frame
  for (const SequenceData& seq : sequences) {
    for (auto& boxes : results_of_frame) boxes.clear();
    for (const TrackingObject& o : seq.results) {
      if (!rules.Loaded(o)) continue;
      if (o.frame < 0) {
        return Status::InvalidArgument("sequence " + seq.name + ": result frame " +
                                       std::to_string(o.frame) + " is negative");
      }
      if (static_cast<size_t>(o.frame) >= results_of_frame.size()) {
        results_of_frame.resize(static_cast<size_t>(o.frame) + 1);
      }
      results_of_frame[o.frame].emplace_back(o.box);
    }
    for (const TrackingObject& o : seq.ground_truth) {
      if (!rules.Loaded(o)) continue;
      if (o.frame < 0) {
        return Status::InvalidArgument("sequence " + seq.name + ": ground truth frame " +
                                       std::to_string(o.frame) + " is negative");
      }
      if (o.type == "dontcare" || rules.IgnoredGroundTruth(o)) continue;
      ++out.num_gt;
      if (static_cast<size_t>(o.frame) >= results_of_frame.size()) continue;  // no result box
      const PreparedBox gt(o.box);
      double best = 0;
      for (const PreparedBox& r : results_of_frame[o.frame]) {
        if (MayOverlap(gt, r)) best = std::max(best, Iou3d(gt, r));
      }
      if (1 - best <= max_cost) ++out.covered;
      best_iou_sum += best;
    }
  }
  if (out.num_gt > 0) {
    const double n = static_cast<double>(out.num_gt);
    out.coverage = static_cast<double>(out.covered) / n;
    out.mean_best_iou = best_iou_sum / n;
  }
  return out;
}

}  // namespace cdkf::eval
