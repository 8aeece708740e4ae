// The service's input: multi-agent frames as core values, and ValidFrames, the frames whose every
// value has been checked once, at the edge they came in by. The service tracks only ValidFrames
// and checks only its policy on them (limits, frame order, run state); the storage adapter trusts
// what the service gives it.
//
// Two edges make ValidFrames: FramesFromWire (wire_adapter.h) for a DDS FrameBatch, and
// ValidateFrames below for frames built in-process (tests, benchmarks, tools).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "cdkf/storage/run_input.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::transport {
struct FrameBatch;
}  // namespace cdkf::transport

namespace cdkf::server {

// One frame as a run receives it; the store keeps it with its batch (storage/run_input.h).
using storage::FrameInput;

// Frames in which every sequence name is non-empty, every frame has an agent, every timestamp
// and pose is finite, every detection box is a valid Box3D (finite, positive sizes) with a score
// in [0, 1], and every ground-truth box is valid. Nothing else: limits, frame order and the run's
// state are the service's policy.
class ValidFrames {
 public:
  ValidFrames() = default;
  const std::vector<FrameInput>& frames() const { return frames_; }
  size_t size() const { return frames_.size(); }
  bool empty() const { return frames_.empty(); }

 private:
  explicit ValidFrames(std::vector<FrameInput> frames) : frames_(std::move(frames)) {}
  friend Result<ValidFrames> ValidateFrames(std::vector<FrameInput> frames);
  friend Result<ValidFrames> FramesFromWire(const transport::FrameBatch& batch);

  std::vector<FrameInput> frames_;
};

// Checks `frames` against ValidFrames' invariant; InvalidArgument naming the first bad field and
// its value ("frames[2].agents[1].detections[0].score: 1.500000 is outside [0, 1]").
Result<ValidFrames> ValidateFrames(std::vector<FrameInput> frames);

}  // namespace cdkf::server
