// The offline work of cdkf track and cdkf eval as functions, for the commands and for the Python
// module (python/): the same code computes what both print, so `cdkf.evaluate` returns the
// document `cdkf eval --json` prints and `cdkf.track` the tracks `cdkf track` writes.
#pragma once

#include <cstdint>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cdkf/dataset/agent_delay.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "commands.h"

namespace cdkf::client {

// The sequences of an evaluation: each seqmap entry with its ground truth and results.
struct EvalSequences {
  std::vector<eval::SequenceData> sequences;
  int64_t frames = 0;  // over all sequences
};

// labels/<seq>.txt and results/<seq>.txt of every entry of the seqmap file. A missing result
// file is a warning on `warnings` (the sequence has no tracks); a missing label file, a malformed
// line or seqmap an error naming the file and line (the first in the seqmap's order). The files
// are read on `jobs` threads (ResolveJobs); warnings and errors are those of reading them in order.
Result<EvalSequences> ReadEvalSequences(const std::string& labels, const std::string& results,
                                        const std::string& seqmap, std::ostream& warnings,
                                        int jobs = 1);

// The evaluation of `in` as `args` asks for it (protocol, iou, classes, fixed, metrics,
// per_recall; the folders of `args` are not read): the document cdkf eval --json prints
// (schema/json/eval.schema.json). Warnings (a class without ground truth, result boxes past the
// last frame) go to `warnings` as "cdkf eval: warning: ..." lines; InvalidArgument for bad
// options or nothing to evaluate, with cdkf eval's message.
Result<nlohmann::json> EvaluationDocument(const EvalArgs& args, const EvalSequences& in,
                                          std::ostream& warnings);

// The late agents of an offline run (cdkf track --agent-delay / --agent-latency): which agents'
// boxes arrive late and how, replayed on each sequence (dataset::ApplyAgentDelays at the
// configuration's frame period, latency_compensation.frame_period_s).
struct OfflineDelays {
  std::vector<dataset::AgentDelay> delays;  // none: every agent in time
  std::vector<std::string> agents;          // the agents' names, ego first
  uint64_t seed = 1;                        // --latency-seed
};

// Tracks one sequence as cdkf track does (aggregate mode: every agent's boxes of a frame in one
// list, the late agents' as their link delivers them): refuses a frame of more than `max_boxes`
// detections (InvalidArgument naming the sequence and frame), warns on `warnings` of a sequence
// without any detection, and advances *next_id (AB3DMOT's id counter carries across sequences).
// Element f of the result holds frame entry.first + f's tracks.
Result<std::vector<std::vector<tracker::TrackOutput>>> TrackOfflineSequence(
    const tracker::CdkfParams& params, tracker::AgentFrames frames, const OfflineDelays& delays,
    const dataset::SeqmapEntry& entry, int max_boxes, int* next_id, std::ostream& warnings,
    const tracker::StepObserver& observe = nullptr);

}  // namespace cdkf::client
