// LatencyHistogram: bucket bounds, quantiles against exact ones, snapshot arithmetic, the JSON
// round trip and its errors, and concurrent Add()s.
#include "cdkf/protocol/latency_histogram.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>
#include <vector>

namespace cdkf::protocol {
namespace {

using std::chrono::microseconds;
using std::chrono::nanoseconds;
using H = LatencyHistogram;

TEST(LatencyHistogramTest, BucketsAreQuarterOctavesAndBoundsBelongToTheLowerBucket) {
  EXPECT_EQ(H::BucketOf(0), 0);
  EXPECT_EQ(H::BucketOf(-5), 0);
  EXPECT_EQ(H::BucketOf(std::nan("")), 0);
  EXPECT_EQ(H::BucketOf(1.0), 0);
  EXPECT_EQ(H::UpperBoundUs(0), 1.0);
  EXPECT_EQ(H::UpperBoundUs(4), 2.0);
  EXPECT_EQ(H::UpperBoundUs(40), 1024.0);
  for (int k = 1; k < H::kBuckets - 1; ++k) {
    const double upper = H::UpperBoundUs(k);
    ASSERT_EQ(H::BucketOf(upper), k) << k;  // upper(k) itself is in bucket k
    ASSERT_EQ(H::BucketOf(std::nextafter(upper, 1e300)), k + 1) << k;
    ASSERT_NEAR(upper / H::UpperBoundUs(k - 1), std::exp2(0.25), 1e-12) << k;
  }
  EXPECT_EQ(H::BucketOf(1e12), H::kBuckets - 1);  // 11.6 days: the overflow bucket
  EXPECT_TRUE(std::isinf(H::UpperBoundUs(H::kBuckets - 1)));
}

TEST(LatencyHistogramTest, QuantilesAreWithinOneBucketAboveTheExactOnes) {
  std::mt19937 rng(3);
  std::lognormal_distribution<double> dist(std::log(800.0), 1.2);  // microseconds
  H h;
  std::vector<double> us;
  for (int i = 0; i < 20000; ++i) {
    us.push_back(dist(rng));
    h.Add(nanoseconds(static_cast<int64_t>(us.back() * 1000)));
  }
  std::vector<double> exact_ns;
  for (double u : us) exact_ns.push_back(std::floor(u * 1000));  // as added: whole nanoseconds
  std::sort(exact_ns.begin(), exact_ns.end());
  const H::Snapshot s = h.Read();
  ASSERT_EQ(s.count, 20000u);
  for (double q : {0.01, 0.5, 0.9, 0.99, 0.999, 1.0}) {
    const size_t rank = static_cast<size_t>(std::ceil(q * exact_ns.size())) - 1;
    const double exact_ms = exact_ns[rank] / 1e6;
    const double got = s.QuantileMs(q);
    EXPECT_GE(got, exact_ms) << q;
    EXPECT_LE(got, exact_ms * std::exp2(0.25) + 1e-12) << q;
  }
  EXPECT_DOUBLE_EQ(s.QuantileMs(1.0), exact_ns.back() / 1e6);  // capped at the maximum
  EXPECT_DOUBLE_EQ(s.max_us, exact_ns.back() / 1e3);
  double sum_ns = 0;
  for (double v : exact_ns) sum_ns += v;
  EXPECT_NEAR(s.MeanMs(), sum_ns / exact_ns.size() / 1e6, 1e-9);
  EXPECT_EQ(H().Read().QuantileMs(0.99), 0.0);  // empty
}

TEST(LatencyHistogramTest, SnapshotsSubtractToWhatWasAddedBetweenAndAdd) {
  H h;
  for (int i = 0; i < 100; ++i) h.Add(microseconds(10));
  const H::Snapshot before = h.Read();
  for (int i = 0; i < 10; ++i) h.Add(microseconds(5000));
  h.Add(microseconds(20));
  const H::Snapshot d = h.Read().Minus(before);
  EXPECT_EQ(d.count, 11u);
  EXPECT_NEAR(d.sum_us, 50020.0, 1e-6);
  EXPECT_EQ(d.QuantileMs(0.05), H::UpperBoundUs(H::BucketOf(20)) / 1000);
  EXPECT_EQ(d.QuantileMs(0.5), 5.0);  // the later maximum caps the bucket's bound
  EXPECT_EQ(d.max_us, 5000.0);
  const H::Snapshot both = before.Plus(d);
  EXPECT_EQ(both.count, 111u);
  EXPECT_EQ(both.counts, h.Read().counts);
  EXPECT_EQ(both.max_us, 5000.0);
}

TEST(LatencyHistogramTest, JsonRoundTripsAndItsErrorsNameTheField) {
  H h;
  for (int i = 1; i <= 1000; ++i) h.Add(microseconds(i * 37));
  h.Add(std::chrono::hours(24));  // the overflow bucket, written with a null bound
  const H::Snapshot s = h.Read();
  const nlohmann::json j = s.ToJson();
  EXPECT_EQ(j["count"], 1001);
  EXPECT_TRUE(j["buckets"].back()[0].is_null());
  EXPECT_DOUBLE_EQ(j["p99_ms"].get<double>(), s.QuantileMs(0.99));
  Result<H::Snapshot> back = H::Snapshot::FromJson(nlohmann::json::parse(j.dump()));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->counts, s.counts);
  EXPECT_EQ(back->count, s.count);
  EXPECT_NEAR(back->sum_us, s.sum_us, 1e-6 * s.sum_us);
  EXPECT_DOUBLE_EQ(back->max_us, s.max_us);

  auto error_of = [](const nlohmann::json& bad) {
    Result<H::Snapshot> r = H::Snapshot::FromJson(bad);
    return r.ok() ? std::string("accepted") : r.status().message();
  };
  EXPECT_NE(error_of(nlohmann::json::array()).find("not a JSON object"), std::string::npos);
  nlohmann::json missing = j;
  missing.erase("buckets");
  EXPECT_NE(error_of(missing).find("\"buckets\" is missing"), std::string::npos);
  nlohmann::json wrong_count = j;
  wrong_count["count"] = 5;
  EXPECT_NE(error_of(wrong_count).find("\"count\" says 5"), std::string::npos);
  nlohmann::json bad_bound = j;
  bad_bound["buckets"][0][0] = 3.0;
  EXPECT_NE(error_of(bad_bound).find("buckets[0]: 3.0 us is not a bucket's upper bound"),
            std::string::npos)
      << error_of(bad_bound);
  nlohmann::json bad_pair = j;
  bad_pair["buckets"][1] = "x";
  EXPECT_NE(error_of(bad_pair).find("buckets[1] is not [upper_us or null, count]"),
            std::string::npos);
}

TEST(LatencyHistogramTest, ConcurrentAddsAreAllCounted) {
  H h;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&h, t] {
      for (int i = 0; i < 50000; ++i) h.Add(microseconds(1 + (i + t) % 3000));
    });
  }
  for (auto& th : threads) th.join();
  const H::Snapshot s = h.Read();
  EXPECT_EQ(s.count, 200000u);
  EXPECT_EQ(s.max_us, 3000.0);
}

}  // namespace
}  // namespace cdkf::protocol
