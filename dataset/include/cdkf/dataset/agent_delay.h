// How late an agent's detections arrive, as a real V2V link delivers them (issue 35). V2V4Real's
// files give every agent's boxes at the ego's timestamp; these replay a link's delay on them
// (cdkf track --agent-delay / --agent-latency, cdkf.track(agent_delay=, agent_latency=)).
//
// A capture c (the agent's boxes of frame c, still where the objects were then, as a delayed
// message carries them) arrives at c + latency. Ego frame f receives the newest capture that has
// arrived by f, with the age f - c frames; while none has, the agent has no boxes. With a fixed
// delay of k frames, frame f receives capture f - k. With a random latency the newest arrived
// capture may be the same as the last frame's (it is delivered again, older) or skip one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/status.h"
#include "cdkf/tracker/ab3dmot.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::dataset {

struct AgentDelay {
  std::string agent;
  int frames = 0;        // [frames] a fixed delay (--agent-delay); 0 = in time
  bool random = false;   // a random latency per capture instead (--agent-latency):
  double mean_ms = 0;    // [ms] max(0, a normal draw of this mean
  double jitter_ms = 0;  // [ms] and this standard deviation)
};

// The largest delay an option takes: 10 s, 100 frames at V2V4Real's 10 Hz.
inline constexpr int kMaxAgentDelayFrames = 100;
inline constexpr double kMaxAgentLatencyMs = 10000;

// Parses NAME=FRAMES options against the agents' names: InvalidArgument naming `option` and the
// spec for a missing '=', a name that is no agent, the ego (agent 0: the frame's own time), a
// count that is not an integer in [0, kMaxAgentDelayFrames], or an agent given twice.
Result<std::vector<AgentDelay>> ParseAgentDelays(const std::vector<std::string>& specs,
                                                 const std::vector<std::string>& agent_names,
                                                 const std::string& option);
// Parses NAME=MEAN_MS[:JITTER_MS] options (random latencies) alike: the mean and the jitter are
// numbers in [0, kMaxAgentLatencyMs].
Result<std::vector<AgentDelay>> ParseAgentLatencies(const std::vector<std::string>& specs,
                                                    const std::vector<std::string>& agent_names,
                                                    const std::string& option);
// Both kinds of option (named in messages as the two options are): an agent given in both is
// refused.
Result<std::vector<AgentDelay>> ParseAgentLinks(
    const std::vector<std::string>& delays, const std::vector<std::string>& latencies,
    const std::vector<std::string>& agent_names, const std::string& delay_option = "--agent-delay",
    const std::string& latency_option = "--agent-latency");

// The capture that each of num_frames frames receives (-1: none yet), for a frame period [s].
// A random latency is drawn per capture from a generator seeded by (seed, sequence, agent), so a
// run is repeatable and every sequence and agent draws its own.
std::vector<int> DeliveredCaptures(const AgentDelay& delay, int num_frames, double frame_period,
                                   uint64_t seed, const std::string& sequence);

// Applies the delays to one sequence's frames (per_agent[a][f], agent_names[a] its name): frame f
// of a late agent gets the boxes of its delivered capture, and ages[a][f] their age [s]
// ((f - c) frame periods; 0 for agents in time). *ages is resized to the agents and frames.
void ApplyAgentDelays(const std::vector<AgentDelay>& delays,
                      const std::vector<std::string>& agent_names, double frame_period,
                      uint64_t seed, const std::string& sequence, tracker::AgentFrames* per_agent,
                      tracker::AgentAges* ages);

}  // namespace cdkf::dataset
