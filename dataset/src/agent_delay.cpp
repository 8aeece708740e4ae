#include "cdkf/dataset/agent_delay.h"

#include <algorithm>
#include <charconv>

#include "cdkf/check.h"

namespace cdkf::dataset {

Result<std::vector<AgentDelay>> ParseAgentDelays(const std::vector<std::string>& specs,
                                                 const std::vector<std::string>& agent_names,
                                                 const std::string& option) {
  std::vector<AgentDelay> out;
  for (const std::string& spec : specs) {
    const std::string what = option + " '" + spec + "'";
    const size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0) {
      return Status::InvalidArgument(what + ": expected NAME=FRAMES, e.g. 1=2");
    }
    AgentDelay d;
    d.agent = spec.substr(0, eq);
    const auto it = std::find(agent_names.begin(), agent_names.end(), d.agent);
    if (it == agent_names.end()) {
      return Status::InvalidArgument(what + ": '" + d.agent + "' is not one of the agents");
    }
    if (it == agent_names.begin()) {
      return Status::InvalidArgument(what + ": '" + d.agent +
                                     "' is the ego (the first agent), whose boxes are the frame's "
                                     "own time");
    }
    const std::string count = spec.substr(eq + 1);
    const auto [end, ec] = std::from_chars(count.data(), count.data() + count.size(), d.frames);
    if (ec != std::errc() || end != count.data() + count.size() || d.frames < 0 ||
        d.frames > kMaxAgentDelayFrames) {
      return Status::InvalidArgument(what + ": the delay must be a whole number of frames in [0, " +
                                     std::to_string(kMaxAgentDelayFrames) + "]");
    }
    for (const AgentDelay& seen : out) {
      if (seen.agent == d.agent) {
        return Status::InvalidArgument(what + ": agent '" + d.agent + "' given twice");
      }
    }
    out.push_back(d);
  }
  return out;
}

void DelayFrames(int frames, std::vector<std::vector<tracker::Detection>>* per_frame) {
  CDKF_CHECK(frames >= 0);
  if (frames == 0) return;
  const size_t n = per_frame->size();
  const size_t k = std::min(static_cast<size_t>(frames), n);
  std::move_backward(per_frame->begin(), per_frame->end() - static_cast<std::ptrdiff_t>(k),
                     per_frame->end());
  for (size_t f = 0; f < k; ++f) (*per_frame)[f].clear();
}

}  // namespace cdkf::dataset
