// cdkf_service_bench's statistics: latency summaries (nearest-rank quantiles), medians, the
// length of a union of time intervals, and the result of a limit measured in process
// (OfflineResult), with their JSON forms. Plain values; no shared state.
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <utility>
#include <vector>

namespace cdkf::bench {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

inline double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
inline double Secs(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// [ms] per frame of `seconds` over `frames`; 0 without frames.
double PerFrameMs(double seconds, int64_t frames);

struct Stats {
  size_t n = 0;
  double mean = 0, p50 = 0, p90 = 0, p99 = 0, max = 0;  // [ms]
};

Stats Summarize(std::vector<double> v);
json ToJson(const Stats& s);

// The median; 0 for none.
double Median(std::vector<double> v);

// Length of the union of the intervals [s].
double UnionSeconds(std::vector<std::pair<Clock::time_point, Clock::time_point>> v);

// A limit measured in process, one thread: frames over the time of the timed units.
struct OfflineResult {
  int64_t frames = 0;
  double seconds = 0;  // [s] wall, summed over the timed units
  double cpu_s = 0;    // [s] CPU of the measuring thread over the same units
  double fps = 0;
  Stats per_unit;             // [ms] per batch (tracking: per frame, the mean of its sequence)
  std::vector<double> units;  // the samples behind per_unit
};

json ToJson(const OfflineResult& r);

// The results of several cycles as one.
OfflineResult Pool(const std::vector<OfflineResult>& v);

}  // namespace cdkf::bench
