// Localization coverage of a result set: how much of the evaluated ground truth some result box
// overlaps, whatever its track id or score. It is the recall an ideal association and score
// threshold could reach with these boxes, so it tells a loss of localization (no box near the
// object, at any stage of a pipeline) apart from a loss in tracking (a box was there but the
// tracker or the threshold dropped it). Scoring the result files of every pipeline stage
// (cdkf track --dump-stages) shows where boxes go missing.
//
// The boxes are those the evaluator (tracking_eval.h) sees: ground truth and results loaded and
// ignored by the same rules (ObjectRules), the same 3D IoU and the same inclusive threshold
// (1 - IoU <= 1 - min_iou). So `covered` bounds the true positives of any evaluator pass from
// above. Track ids may repeat here; EvaluateTracking rejects that.
//
// Pure computation on in-memory data; no I/O. Thread-compatible.
#pragma once

#include <cstdint>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"

namespace cdkf::eval {

struct CoverageSummary {
  int64_t num_gt = 0;   // evaluated ground-truth boxes: loaded, not DontCare, not ignored
  int64_t covered = 0;  // of those, with a result box of the frame at 3D IoU >= min_iou
  // covered / num_gt, in [0, 1]; 0 when num_gt is 0.
  double coverage = 0;
  // Mean over the evaluated ground-truth boxes of the best 3D IoU with any result box of the
  // same frame (0 for a box without one), in [0, 1]; 0 when num_gt is 0.
  double mean_best_iou = 0;
};

// Coverage of all sequences together. Uses options.object_class, min_iou, max_truncation and
// max_occlusion; the protocol and the pass options do not matter. InvalidArgument as
// EvaluateTracking for an option out of range or a negative frame number.
Result<CoverageSummary> EvaluateCoverage(const std::vector<SequenceData>& sequences,
                                         const EvalOptions& options);

}  // namespace cdkf::eval
