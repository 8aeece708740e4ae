// A fixed delay of an agent's detections, as a real V2V link delivers them: with a delay of k
// frames, ego frame t receives the agent's boxes of frame t - k (still where they were at t - k,
// as a delayed message carries them), and the first k frames receive none. V2V4Real's files give
// every agent's boxes at the ego's timestamp; this makes the experiment of issue 35 (cdkf track
// --agent-delay NAME=FRAMES).
#pragma once

#include <string>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::dataset {

struct AgentDelay {
  std::string agent;
  int frames = 0;  // [frames] 0 = in time
};

// The largest delay an option takes [frames]: 10 s at V2V4Real's 10 Hz.
inline constexpr int kMaxAgentDelayFrames = 100;

// Parses NAME=FRAMES options against the agents' names: InvalidArgument naming `option` and the
// spec for a missing '=', a name that is no agent, the ego (agent 0: the frame's own time), a
// count that is not an integer in [0, kMaxAgentDelayFrames], or an agent given twice.
Result<std::vector<AgentDelay>> ParseAgentDelays(const std::vector<std::string>& specs,
                                                 const std::vector<std::string>& agent_names,
                                                 const std::string& option);

// Delays one agent's frames (per_frame[f]: its boxes of frame f) by `frames`: element f becomes
// the boxes of frame f - frames, the first `frames` elements none. REQUIRES: frames >= 0.
void DelayFrames(int frames, std::vector<std::vector<tracker::Detection>>* per_frame);

}  // namespace cdkf::dataset
