#include "cdkf/dataset/agent_delay.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <random>

#include "cdkf/check.h"

namespace cdkf::dataset {
namespace {

// The agent a spec names: its name checked against the agents (not the ego) and the specs
// before it. *rest is what follows the '='.
Status ParseAgentName(const std::string& spec, const std::vector<std::string>& agent_names,
                      const std::vector<AgentDelay>& seen, const std::string& what,
                      const char* form, AgentDelay* d, std::string* rest) {
  const size_t eq = spec.find('=');
  if (eq == std::string::npos || eq == 0) {
    return Status::InvalidArgument(what + ": expected " + form);
  }
  d->agent = spec.substr(0, eq);
  const auto it = std::find(agent_names.begin(), agent_names.end(), d->agent);
  if (it == agent_names.end()) {
    return Status::InvalidArgument(what + ": '" + d->agent + "' is not one of the agents");
  }
  if (it == agent_names.begin()) {
    return Status::InvalidArgument(what + ": '" + d->agent +
                                   "' is the ego (the first agent), whose boxes are the frame's "
                                   "own time");
  }
  for (const AgentDelay& s : seen) {
    if (s.agent == d->agent) {
      return Status::InvalidArgument(what + ": agent '" + d->agent + "' given twice");
    }
  }
  *rest = spec.substr(eq + 1);
  return Status::Ok();
}

bool ParseWhole(const std::string& s, double* v) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && end == s.data() + s.size() && std::isfinite(*v);
}

// FNV-1a over the seed and the names: every (seed, sequence, agent) draws its own stream.
uint64_t StreamSeed(uint64_t seed, const std::string& sequence, const std::string& agent) {
  uint64_t h = 1469598103934665603ULL;
  auto mix = [&h](unsigned char c) {
    h ^= c;
    h *= 1099511628211ULL;
  };
  for (int i = 0; i < 8; ++i) mix(static_cast<unsigned char>(seed >> (8 * i)));
  for (char c : sequence) mix(static_cast<unsigned char>(c));
  mix(0);
  for (char c : agent) mix(static_cast<unsigned char>(c));
  return h;
}

// A standard normal draw by Box-Muller on the 64-bit Mersenne Twister, whose output the standard
// fixes (std::normal_distribution's is not: it differs between standard libraries).
double StandardNormal(std::mt19937_64& gen) {
  auto uniform = [&gen] { return (static_cast<double>(gen() >> 11) + 0.5) * 0x1.0p-53; };
  const double u1 = uniform(), u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// Parses NAME=VALUE specs: the agent by ParseAgentName, the value by value(what, text, &delay).
template <typename ParseValue>
Result<std::vector<AgentDelay>> ParseSpecs(const std::vector<std::string>& specs,
                                           const std::vector<std::string>& agent_names,
                                           const std::string& option, const char* form,
                                           ParseValue value) {
  std::vector<AgentDelay> out;
  for (const std::string& spec : specs) {
    const std::string what = option + " '" + spec + "'";
    AgentDelay d;
    std::string text;
    CDKF_RETURN_IF_ERROR(ParseAgentName(spec, agent_names, out, what, form, &d, &text));
    CDKF_RETURN_IF_ERROR(value(what, text, &d));
    out.push_back(d);
  }
  return out;
}

}  // namespace

Result<std::vector<AgentDelay>> ParseAgentDelays(const std::vector<std::string>& specs,
                                                 const std::vector<std::string>& agent_names,
                                                 const std::string& option) {
  return ParseSpecs(specs, agent_names, option, "NAME=FRAMES, e.g. 1=2",
                    [](const std::string& what, const std::string& count, AgentDelay* d) {
                      const auto [end, ec] =
                          std::from_chars(count.data(), count.data() + count.size(), d->frames);
                      if (ec != std::errc() || end != count.data() + count.size() ||
                          d->frames < 0 || d->frames > kMaxAgentDelayFrames) {
                        return Status::InvalidArgument(
                            what + ": the delay must be a whole number of frames in [0, " +
                            std::to_string(kMaxAgentDelayFrames) + "]");
                      }
                      return Status::Ok();
                    });
}

Result<std::vector<AgentDelay>> ParseAgentLatencies(const std::vector<std::string>& specs,
                                                    const std::vector<std::string>& agent_names,
                                                    const std::string& option) {
  return ParseSpecs(
      specs, agent_names, option, "NAME=MEAN_MS[:JITTER_MS], e.g. 1=150:50",
      [](const std::string& what, const std::string& value, AgentDelay* d) {
        d->random = true;
        const size_t colon = value.find(':');
        const std::string mean = value.substr(0, colon);
        const std::string jitter = colon == std::string::npos ? "0" : value.substr(colon + 1);
        const auto in_range = [](double v) { return v >= 0 && v <= kMaxAgentLatencyMs; };
        const std::string range =
            "[0, " + std::to_string(static_cast<int>(kMaxAgentLatencyMs)) + "]";
        if (!ParseWhole(mean, &d->mean_ms) || !in_range(d->mean_ms)) {
          return Status::InvalidArgument(what + ": the mean latency '" + mean +
                                         "' must be a number of milliseconds in " + range);
        }
        if (!ParseWhole(jitter, &d->jitter_ms) || !in_range(d->jitter_ms)) {
          return Status::InvalidArgument(what + ": the jitter '" + jitter +
                                         "' must be a number of milliseconds in " + range);
        }
        return Status::Ok();
      });
}

Result<std::vector<AgentDelay>> ParseAgentLinks(const std::vector<std::string>& delays,
                                                const std::vector<std::string>& latencies,
                                                const std::vector<std::string>& agent_names,
                                                const std::string& delay_option,
                                                const std::string& latency_option) {
  Result<std::vector<AgentDelay>> fixed = ParseAgentDelays(delays, agent_names, delay_option);
  if (!fixed.ok()) return fixed.status();
  Result<std::vector<AgentDelay>> random =
      ParseAgentLatencies(latencies, agent_names, latency_option);
  if (!random.ok()) return random.status();
  for (const AgentDelay& r : *random) {
    for (const AgentDelay& f : *fixed) {
      if (f.agent == r.agent) {
        return Status::InvalidArgument("agent '" + r.agent + "' has both " + delay_option +
                                       " and " + latency_option);
      }
    }
    fixed->push_back(r);
  }
  return fixed;
}

std::vector<int> DeliveredCaptures(const AgentDelay& delay, int num_frames, double frame_period,
                                   uint64_t seed, const std::string& sequence) {
  CDKF_CHECK(frame_period > 0);
  std::vector<int> out(static_cast<size_t>(std::max(num_frames, 0)), -1);
  if (!delay.random) {
    for (int f = delay.frames; f < num_frames; ++f) out[f] = f - delay.frames;
    return out;
  }
  // Arrival frame of every capture; frame f takes the newest capture arrived by then.
  std::mt19937_64 gen(StreamSeed(seed, sequence, delay.agent));
  std::vector<double> arrival(out.size());
  for (size_t c = 0; c < arrival.size(); ++c) {
    const double ms = std::max(0.0, delay.mean_ms + delay.jitter_ms * StandardNormal(gen));
    arrival[c] = static_cast<double>(c) + ms / 1000.0 / frame_period;
  }
  constexpr double kSlack = 1e-9;  // [frames] a latency of exactly k periods arrives at c + k
  for (int f = 0; f < num_frames; ++f) {
    // The newest capture arrived by f; none newer than the last frame's: it is kept.
    const int kept = f > 0 ? out[f - 1] : -1;
    out[f] = kept;
    for (int c = f; c > kept; --c) {
      if (arrival[c] <= f + kSlack) {
        out[f] = c;
        break;
      }
    }
  }
  return out;
}

void ApplyAgentDelays(const std::vector<AgentDelay>& delays,
                      const std::vector<std::string>& agent_names, double frame_period,
                      uint64_t seed, const std::string& sequence, tracker::AgentFrames* per_agent,
                      tracker::AgentAges* ages) {
  CDKF_CHECK(agent_names.size() == per_agent->size());
  ages->assign(per_agent->size(), {});
  for (const AgentDelay& d : delays) {
    const size_t a = static_cast<size_t>(
        std::find(agent_names.begin(), agent_names.end(), d.agent) - agent_names.begin());
    if (a >= per_agent->size()) continue;
    std::vector<std::vector<tracker::Detection>>& frames = (*per_agent)[a];
    const int n = static_cast<int>(frames.size());
    const std::vector<int> captures = DeliveredCaptures(d, n, frame_period, seed, sequence);
    std::vector<std::vector<tracker::Detection>> delivered(frames.size());
    std::vector<double>& age = (*ages)[a];
    age.assign(frames.size(), 0.0);
    for (int f = 0; f < n; ++f) {
      if (captures[f] < 0) continue;
      delivered[f] = frames[captures[f]];
      age[f] = (f - captures[f]) * frame_period;
    }
    frames = std::move(delivered);
  }
}

}  // namespace cdkf::dataset
