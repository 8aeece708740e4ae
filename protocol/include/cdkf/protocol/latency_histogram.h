// LatencyHistogram: durations counted in logarithmic buckets, for the server's per-stage
// latencies (queue, tracking, commit queue, commit, ...), which cdkf-server reports in its status
// reply and cdkf_service_bench reads per benchmark configuration.
//
// Bucket k counts the durations d with upper(k-1) < d <= upper(k), upper(k) = 1 us x 2^(k/4):
// four buckets per octave, so a quantile read off the histogram (the upper bound of its bucket)
// is at most 19 % above the exact one. Bucket 0 holds everything up to 1 us, the last one
// everything above 2^28 us (about 4.5 minutes).
//
// Add() is lock-free and may be called from any number of threads; Read() takes a snapshot whose
// counts may be a few Add()s apart from each other (each count is exact on its own). Snapshots
// subtract (the durations added between two readings) and add (several phases together).
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>

#include "cdkf/status.h"

namespace cdkf::protocol {

class LatencyHistogram {
 public:
  static constexpr int kBucketsPerOctave = 4;
  static constexpr int kOctaves = 28;
  static constexpr int kBuckets = kBucketsPerOctave * kOctaves + 2;  // + bucket 0 and overflow

  // The upper bound of bucket k [us]; infinity for the last bucket.
  static double UpperBoundUs(int bucket);
  // The bucket of a duration of `us` microseconds (negative or NaN: bucket 0).
  static int BucketOf(double us);

  struct Snapshot {
    std::array<uint64_t, kBuckets> counts{};
    uint64_t count = 0;
    double sum_us = 0;
    double max_us = 0;  // of a difference or a sum: the upper bound of its highest bucket

    // The upper bound [ms] of the bucket holding the q-quantile (the smallest duration d such that
    // at least q x count durations are <= d), capped at max_us; 0 for an empty snapshot.
    double QuantileMs(double q) const;
    double MeanMs() const {
      return count == 0 ? 0.0 : sum_us / 1000.0 / static_cast<double>(count);
    }
    // The durations added after `earlier` (a snapshot of the same histogram read before).
    Snapshot Minus(const Snapshot& earlier) const;
    Snapshot Plus(const Snapshot& other) const;

    // {"count", "mean_ms", "p50_ms", "p90_ms", "p99_ms", "max_ms", "buckets": [[upper_us, n], ...]}
    // with the non-empty buckets only (the last bucket's upper bound is written as null).
    nlohmann::json ToJson() const;
    // The inverse of ToJson (the quantiles are recomputed, not read); InvalidArgument naming the
    // field when the JSON is not such an object.
    static Result<Snapshot> FromJson(const nlohmann::json& j);
  };

  void Add(std::chrono::nanoseconds d);
  Snapshot Read() const;

 private:
  std::array<std::atomic<uint64_t>, kBuckets> counts_{};
  std::atomic<uint64_t> sum_ns_{0};
  std::atomic<uint64_t> max_ns_{0};
};

}  // namespace cdkf::protocol
