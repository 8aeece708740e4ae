// What the service computes about a run's frames beyond tracking them: the per-frame counts
// stored with every frame row, and the evaluation stored when the run ends.
#pragma once

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::server {

struct FrameCounts {
  int tp = 0, fp = 0, fn = 0, ids = 0;
};

// Per-frame CLEAR-style counts: tracks matched to ground truth by Hungarian on 1 - IoU3D with
// IoU >= min_iou; an ID switch when a ground-truth id is matched to another track id than at its
// previous match. `last_match` carries gt id -> track id between frames of a sequence. Every
// ground-truth box but "dontcare" counts, in either protocol: the counts are a live view of the
// run, the protocols' filters apply to the evaluation below.
FrameCounts CountFrame(const std::vector<tracker::TrackOutput>& tracks,
                       const std::vector<eval::TrackingObject>& ground_truth, double min_iou,
                       std::map<int, int>* last_match);

// The evaluation of finished sequences as JSON: {"iou": ..., "overall": {"3d": {...},
// "ab3dmot": {...}}, "per_sequence": {"0000": {"3d": {...}, "ab3dmot": {...}}, ...}} with
// AB3DMOT's metrics (percentages as cdkf eval --json prints them; schema/README.md). `stop`, if
// given, is asked as the evaluation goes (eval::EvalOptions::stop): once it says so the result is
// InvalidArgument eval::kStopped.
//
// Only the sequences in `labelled` (those with a frame that carries ground truth) are evaluated;
// the others are listed under "not_evaluated_sequences". When none is labelled the run is not
// evaluated: {"evaluated": false, "not_evaluated": why, "iou": ..., "overall": {},
// "per_sequence": {}, "not_evaluated_sequences": [...]}, never an all-zero evaluation.
// An evaluated document has "evaluated": true. Either carries `input` (what the run received:
// InputFingerprint::Document, input_fingerprint.h) as "input", unless it is null.
Result<std::string> EvaluationJson(const std::vector<eval::SequenceData>& sequences, double iou,
                                   const std::set<std::string>& labelled,
                                   const nlohmann::json& input = nullptr,
                                   std::function<bool()> stop = nullptr);

}  // namespace cdkf::server
