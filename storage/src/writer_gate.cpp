#include "cdkf/storage/writer_gate.h"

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
  }
  cv_.notify_all();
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
