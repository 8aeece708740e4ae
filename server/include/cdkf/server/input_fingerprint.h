// InputFingerprint: what a run's evaluation was computed on, as SHA-256 fingerprints of the
// frames the run received: the whole input, each agent's detections and pose, the ground truth,
// and the sequences with their frame ranges. The bytes hashed are a canonical encoding of the
// values (names length-prefixed, integers and the bit patterns of doubles little-endian), not of
// files or paths, so the same data files give the same fingerprints on any machine and under any
// folder name. Timestamps are not part of it.
//
// The run's evaluation document carries Document() under "input" (server/evaluation.h), so a
// comparison of two runs can tell whether they saw the same data. A resumed run replays its
// stored frames through Add and gets the fingerprints of an uninterrupted run.
//
// Thread-compatible (a RunSession's, under its tracking lock). Move-only.
#pragma once

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cdkf/server/frames.h"

namespace cdkf::server {

class InputFingerprint {
 public:
  InputFingerprint();
  ~InputFingerprint();
  InputFingerprint(InputFingerprint&&) noexcept;
  InputFingerprint& operator=(InputFingerprint&&) noexcept;

  // Adds one received frame (in the order the run received them).
  void Add(const FrameInput& frame);

  // {"sha256": whole input, "frames": N, "boxes": N,
  //  "agents": [{"index": 0, "frames": N, "boxes": N, "sha256": ...}, ...],
  //  "labels": {"frames": N (with ground truth), "boxes": N, "sha256": ...},
  //  "sequences": {"sha256": ..., "list": [{"name", "first", "last", "frames"}, ...]}}
  // with lower-case hex digests. Add may go on after it.
  nlohmann::json Document() const;

 private:
  struct Digests;
  std::unique_ptr<Digests> d_;
};

}  // namespace cdkf::server
