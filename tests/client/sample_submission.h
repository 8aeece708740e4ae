// The submission of the committed sample (data/sample, two agents, with labels) that the tests
// against a real cdkf-server send: `cdkf submit --json` options in the given partition.
#pragma once

#include <string>

#include "commands.h"

namespace cdkf::testing {

inline client::ServiceArgs SampleSubmission(const std::string& partition, const std::string& name,
                                    const std::string& preset, int batch_frames) {
  const std::string sample = CDKF_SAMPLE_DIR;
  client::ServiceArgs a;
  a.partition = partition;
  a.timeout_ms = 8000;
  a.json = true;
  a.det = {"ego=" + sample + "/detection/ego", "1=" + sample + "/detection/1"};
  a.labels = sample + "/label";
  a.seqmap = sample + "/seqmap.txt";
  a.preset = preset;
  a.name = name;
  a.batch_frames = batch_frames;
  return a;
}

}  // namespace cdkf::testing
