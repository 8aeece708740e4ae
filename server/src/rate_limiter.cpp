#include "rate_limiter.h"

#include <algorithm>
#include <cmath>

namespace cdkf::server {

double TokenBucket::TokensAt(Clock::time_point now) const {
  const double elapsed = std::max(0.0, std::chrono::duration<double>(now - at_).count());
  return std::min(burst_, tokens_ + elapsed * rate_);
}

std::optional<TokenBucket::Clock::duration> TokenBucket::Take(Clock::time_point now) {
  tokens_ = TokensAt(now);
  at_ = std::max(at_, now);
  if (tokens_ >= 1.0) {
    tokens_ -= 1.0;
    return std::nullopt;
  }
  const double wait_s = (1.0 - tokens_) / rate_;
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait_s));
}

bool TokenBucket::Full(Clock::time_point now) const { return TokensAt(now) >= burst_; }

std::optional<TokenBucket::Clock::duration> RateLimiter::Take(const std::string& key,
                                                              TokenBucket::Clock::time_point now) {
  if (per_minute_ <= 0) return std::nullopt;
  MutexLock l(&mu_);
  auto it = buckets_.find(key);
  if (it == buckets_.end()) {
    if (buckets_.size() >= max_keys_) {
      std::erase_if(buckets_, [&](const auto& kv) { return kv.second.Full(now); });
    }
    it = buckets_.emplace(key, TokenBucket(per_minute_ / 60.0, burst_, now)).first;
  }
  return it->second.Take(now);
}

}  // namespace cdkf::server
