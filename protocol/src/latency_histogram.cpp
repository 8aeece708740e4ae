#include "cdkf/protocol/latency_histogram.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

namespace cdkf::protocol {

double LatencyHistogram::UpperBoundUs(int bucket) {
  if (bucket >= kBuckets - 1) return std::numeric_limits<double>::infinity();
  return std::exp2(static_cast<double>(std::max(bucket, 0)) / kBucketsPerOctave);
}

int LatencyHistogram::BucketOf(double us) {
  if (!(us > 1.0)) return 0;  // also negative and NaN
  if (us > UpperBoundUs(kBuckets - 2)) return kBuckets - 1;
  int k = static_cast<int>(std::ceil(kBucketsPerOctave * std::log2(us)));
  k = std::clamp(k, 1, kBuckets - 2);
  // log2 may be off by an ulp next to a bound: settle on upper(k - 1) < us <= upper(k).
  while (k > 1 && us <= UpperBoundUs(k - 1)) --k;
  while (k < kBuckets - 2 && us > UpperBoundUs(k)) ++k;
  return k;
}

void LatencyHistogram::Add(std::chrono::nanoseconds d) {
  const int64_t ns = std::max<int64_t>(0, d.count());
  counts_[static_cast<size_t>(BucketOf(static_cast<double>(ns) / 1000.0))].fetch_add(
      1, std::memory_order_relaxed);
  sum_ns_.fetch_add(static_cast<uint64_t>(ns), std::memory_order_relaxed);
  uint64_t max = max_ns_.load(std::memory_order_relaxed);
  while (
      static_cast<uint64_t>(ns) > max &&
      !max_ns_.compare_exchange_weak(max, static_cast<uint64_t>(ns), std::memory_order_relaxed)) {
  }
}

LatencyHistogram::Snapshot LatencyHistogram::Read() const {
  Snapshot s;
  for (int k = 0; k < kBuckets; ++k) {
    s.counts[static_cast<size_t>(k)] =
        counts_[static_cast<size_t>(k)].load(std::memory_order_relaxed);
    s.count += s.counts[static_cast<size_t>(k)];
  }
  s.sum_us = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) / 1000.0;
  s.max_us = static_cast<double>(max_ns_.load(std::memory_order_relaxed)) / 1000.0;
  return s;
}

double LatencyHistogram::Snapshot::QuantileMs(double q) const {
  if (count == 0) return 0.0;
  const double want = std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(count));
  const uint64_t target = std::max<uint64_t>(1, static_cast<uint64_t>(want));
  uint64_t seen = 0;
  for (int k = 0; k < kBuckets; ++k) {
    seen += counts[static_cast<size_t>(k)];
    if (seen >= target) return std::min(UpperBoundUs(k), max_us) / 1000.0;
  }
  return max_us / 1000.0;
}

namespace {

// The upper bound of the highest non-empty bucket, capped at `cap` (the overflow bucket: cap).
double HighestBound(const LatencyHistogram::Snapshot& s, double cap) {
  for (int k = LatencyHistogram::kBuckets - 1; k >= 0; --k)
    if (s.counts[static_cast<size_t>(k)] > 0)
      return std::min(LatencyHistogram::UpperBoundUs(k), cap);
  return 0.0;
}

}  // namespace

LatencyHistogram::Snapshot LatencyHistogram::Snapshot::Minus(const Snapshot& earlier) const {
  Snapshot d;
  for (size_t k = 0; k < counts.size(); ++k) {
    d.counts[k] = counts[k] >= earlier.counts[k] ? counts[k] - earlier.counts[k] : 0;
    d.count += d.counts[k];
  }
  d.sum_us = std::max(0.0, sum_us - earlier.sum_us);
  d.max_us = HighestBound(d, max_us);
  return d;
}

LatencyHistogram::Snapshot LatencyHistogram::Snapshot::Plus(const Snapshot& other) const {
  Snapshot s;
  for (size_t k = 0; k < counts.size(); ++k) {
    s.counts[k] = counts[k] + other.counts[k];
    s.count += s.counts[k];
  }
  s.sum_us = sum_us + other.sum_us;
  s.max_us = std::max(max_us, other.max_us);
  return s;
}

nlohmann::json LatencyHistogram::Snapshot::ToJson() const {
  nlohmann::json buckets = nlohmann::json::array();
  for (int k = 0; k < kBuckets; ++k) {
    const uint64_t n = counts[static_cast<size_t>(k)];
    if (n == 0) continue;
    const double upper = UpperBoundUs(k);
    buckets.push_back({std::isfinite(upper) ? nlohmann::json(upper) : nlohmann::json(nullptr), n});
  }
  return {{"count", count},
          {"mean_ms", MeanMs()},
          {"p50_ms", QuantileMs(0.5)},
          {"p90_ms", QuantileMs(0.9)},
          {"p99_ms", QuantileMs(0.99)},
          {"max_ms", max_us / 1000.0},
          {"buckets", buckets}};
}

Result<LatencyHistogram::Snapshot> LatencyHistogram::Snapshot::FromJson(const nlohmann::json& j) {
  auto bad = [](const std::string& what) {
    return Status::InvalidArgument("latency histogram: " + what);
  };
  if (!j.is_object()) return bad("not a JSON object");
  for (const char* key : {"count", "mean_ms", "max_ms", "buckets"})
    if (!j.contains(key)) return bad(std::string("\"") + key + "\" is missing");
  if (!j["count"].is_number_unsigned() && !(j["count"].is_number_integer() && j["count"] >= 0))
    return bad("\"count\" is not a non-negative integer");
  if (!j["mean_ms"].is_number() || !j["max_ms"].is_number())
    return bad("\"mean_ms\" / \"max_ms\" is not a number");
  if (!j["buckets"].is_array()) return bad("\"buckets\" is not an array");
  Snapshot s;
  for (size_t i = 0; i < j["buckets"].size(); ++i) {
    const nlohmann::json& b = j["buckets"][i];
    const std::string where = "buckets[" + std::to_string(i) + "]";
    if (!b.is_array() || b.size() != 2 || !(b[0].is_number() || b[0].is_null()) ||
        !b[1].is_number_unsigned()) {
      return bad(where + " is not [upper_us or null, count]");
    }
    const int k = b[0].is_null() ? kBuckets - 1 : BucketOf(b[0].get<double>());
    if (!b[0].is_null() && UpperBoundUs(k) != b[0].get<double>())
      return bad(where + ": " + b[0].dump() + " us is not a bucket's upper bound");
    s.counts[static_cast<size_t>(k)] += b[1].get<uint64_t>();
    s.count += b[1].get<uint64_t>();
  }
  if (s.count != j["count"].get<uint64_t>())
    return bad("the buckets hold " + std::to_string(s.count) + " durations, \"count\" says " +
               j["count"].dump());
  s.sum_us = j["mean_ms"].get<double>() * 1000.0 * static_cast<double>(s.count);
  s.max_us = j["max_ms"].get<double>() * 1000.0;
  return s;
}

}  // namespace cdkf::protocol
