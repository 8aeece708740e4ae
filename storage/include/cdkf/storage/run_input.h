// FrameInput: one multi-agent frame as a run receives it (every agent's pose and detections, and
// the frame's ground truth when it has one). The tracking service tracks these
// (server/frames.h); the run store keeps them with the batch they came in, so that a run cut
// short can be replayed exactly (input_codec.h).
#pragma once

#include <string>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::storage {

struct FrameInput {
  std::string sequence;
  int frame = 0;
  double timestamp = 0;                     // [s]
  std::vector<tracker::AgentFrame> agents;  // agent 0 is the ego
  bool has_ground_truth = false;
  std::vector<eval::TrackingObject> ground_truth;  // boxes with ids, in the ego frame
};

}  // namespace cdkf::storage
