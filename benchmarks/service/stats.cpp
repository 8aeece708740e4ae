#include "stats.h"

#include <algorithm>
#include <cmath>

namespace cdkf::bench {

double PerFrameMs(double seconds, int64_t frames) {
  return frames > 0 ? 1000 * seconds / static_cast<double>(frames) : 0;
}

Stats Summarize(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double p) {  // nearest rank
    const size_t k = static_cast<size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  s.p50 = rank(0.50);
  s.p90 = rank(0.90);
  s.p99 = rank(0.99);
  s.max = v.back();
  return s;
}

json ToJson(const Stats& s) {
  return {{"n", s.n},        {"mean_ms", s.mean}, {"p50_ms", s.p50},
          {"p90_ms", s.p90}, {"p99_ms", s.p99},   {"max_ms", s.max}};
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty()      ? 0
         : v.size() % 2 ? v[v.size() / 2]
                        : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

double UnionSeconds(std::vector<std::pair<Clock::time_point, Clock::time_point>> v) {
  std::sort(v.begin(), v.end());
  double total = 0;
  Clock::time_point a{}, b{};
  bool open = false;
  for (const auto& [s, e] : v) {
    if (open && s <= b) {
      b = std::max(b, e);
      continue;
    }
    if (open) total += Secs(b - a);
    a = s;
    b = e;
    open = true;
  }
  if (open) total += Secs(b - a);
  return total;
}

json ToJson(const OfflineResult& r) {
  return {{"frames", r.frames},
          {"seconds", r.seconds},
          {"cpu_s", r.cpu_s},
          {"frames_per_s", r.fps},
          {"cpu_ms_per_frame", 1000 * r.cpu_s / static_cast<double>(r.frames)},
          {"per_unit", ToJson(r.per_unit)}};
}

OfflineResult Pool(const std::vector<OfflineResult>& v) {
  OfflineResult r;
  std::vector<double> units;
  for (const OfflineResult& x : v) {
    r.frames += x.frames;
    r.seconds += x.seconds;
    r.cpu_s += x.cpu_s;
    units.insert(units.end(), x.units.begin(), x.units.end());
  }
  r.fps = static_cast<double>(r.frames) / r.seconds;
  r.per_unit = Summarize(units);
  r.units = std::move(units);
  return r;
}

}  // namespace cdkf::bench
