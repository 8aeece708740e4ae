// A one-line progress bar for long commands, drawn on stderr only when stderr is a terminal.
// Not thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace cdkf::client {

class Progress {
 public:
  // `total` units of work called `unit` (e.g. "frames"); `label` prefixes the bar.
  Progress(std::string label, int64_t total, std::string unit);
  ~Progress();

  // Adds `n` finished units and redraws at most ten times a second.
  void Advance(int64_t n = 1);
  // Text shown after the rate (e.g. "3 batches in flight").
  void SetDetail(std::string detail) { detail_ = std::move(detail); }
  // Draws the final state and ends the line.
  void Finish();

  double Rate() const;  // units per second so far
  int64_t done() const { return done_; }

 private:
  void Draw(bool force);

  std::string label_;
  std::string unit_;
  std::string detail_;
  int64_t total_;
  int64_t done_ = 0;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace cdkf::client
