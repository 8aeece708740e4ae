// TokenBucket and RateLimiter: how often a client may do something (begin a run). A bucket holds
// up to `burst` tokens and gains `rate` tokens a second; each action takes one, and an action
// without a token is refused with the time until the next one. Time enters as data, so the
// tests step it.
//
// TokenBucket is a value (thread-compatible); RateLimiter keeps one bucket per key and is
// thread-safe. It forgets the buckets that have refilled to `burst` (a new bucket would be the
// same) once it holds more than `max_keys`.
#pragma once

#include <chrono>
#include <cstddef>
#include <map>
#include <optional>
#include <string>

#include "cdkf/mutex.h"

namespace cdkf::server {

class TokenBucket {
 public:
  using Clock = std::chrono::steady_clock;
  // REQUIRES: rate > 0, burst >= 1. Starts full.
  TokenBucket(double rate_per_s, double burst, Clock::time_point now)
      : rate_(rate_per_s), burst_(burst), tokens_(burst), at_(now) {}

  // Takes a token: nullopt when taken, else the wait until one is there (nothing taken).
  std::optional<Clock::duration> Take(Clock::time_point now);
  // Whether it has refilled to its burst by `now`.
  bool Full(Clock::time_point now) const;

 private:
  double TokensAt(Clock::time_point now) const;

  double rate_;    // [1/s]
  double burst_;   // [tokens]
  double tokens_;  // [tokens] at at_
  Clock::time_point at_;
};

class RateLimiter {
 public:
  // `per_minute` actions a minute for each key, `burst` at once; per_minute 0: no limit.
  RateLimiter(int per_minute, int burst, size_t max_keys = 65536)
      : per_minute_(per_minute), burst_(burst < 1 ? 1 : burst), max_keys_(max_keys) {}

  // nullopt when `key` may act now (a token taken), else how long until it may.
  std::optional<TokenBucket::Clock::duration> Take(const std::string& key,
                                                   TokenBucket::Clock::time_point now)
      EXCLUDES(mu_);
  int per_minute() const { return per_minute_; }
  int burst() const { return burst_; }

 private:
  const int per_minute_;
  const int burst_;
  const size_t max_keys_;
  Mutex mu_;
  std::map<std::string, TokenBucket> buckets_ GUARDED_BY(mu_);
};

}  // namespace cdkf::server
