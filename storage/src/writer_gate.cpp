#include "cdkf/storage/writer_gate.h"

#include <algorithm>

#include "cdkf/check.h"

namespace cdkf::storage {

void WriterGate::EnterWrite() {
  std::unique_lock<std::mutex> l(mu_);
  cv_.wait(l, [&] { return !asked_ && !held_; });
  ++writing_;
}

void WriterGate::ExitWrite() {
  {
    std::lock_guard<std::mutex> l(mu_);
    CDKF_CHECK(writing_ > 0);
    --writing_;
    last_exit_ = std::chrono::steady_clock::now();
  }
  cv_.notify_all();
}

bool WriterGate::AcquireWhenQuiet(std::chrono::steady_clock::duration quiet,
                                  std::chrono::steady_clock::time_point deadline) {
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    const auto now = std::chrono::steady_clock::now();
    const bool free = !asked_ && !held_ && writing_ == 0;
    if (free && now - last_exit_ >= quiet) {
      held_ = true;
      return true;
    }
    if (now >= deadline) return false;
    // Woken by a transaction's end (ExitWrite notifies); otherwise the quiet time or the
    // deadline, whichever comes first (a transaction that starts meanwhile is seen then).
    const auto wake = free ? std::min(deadline, last_exit_ + quiet) : deadline;
    cv_.wait_until(l, wake);
  }
}

void WriterGate::Acquire() {
  std::unique_lock<std::mutex> l(mu_);
  cv_.wait(l, [&] { return !asked_ && !held_; });  // one holder at a time
  asked_ = true;
  cv_.wait(l, [&] { return writing_ == 0; });
  asked_ = false;
  held_ = true;
}

void WriterGate::Release() {
  {
    std::lock_guard<std::mutex> l(mu_);
    CDKF_CHECK(held_);
    held_ = false;
  }
  cv_.notify_all();
}

}  // namespace cdkf::storage
