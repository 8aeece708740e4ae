// Writes simulated sequences in the layout of shared/data/v2v4real/train, plus what the real data
// lacks (see schema in data/README.md):
//
//   seqmap.txt                      SSSS empty 000000 LLLLLL
//   label/SSSS.txt                  ground truth, KITTI tracking labels in the ego frame
//   detection/<agent>/SSSS.txt      AB3DMOT detections projected into the ego frame with the
//                                   agent's reported (noisy) pose, as in V2V4Real
//   detection_local/<agent>/SSSS.txt  the same detections in the agent's own sensor frame
//   pose/<agent>/SSSS.txt           per frame: frame, reported ego_T_agent (16 values, row-major
//                                   4x4), true ego_T_agent (16 values)
//   scene.json                      every generation parameter and per-sequence facts
//
// Agents are named "ego", "1", "2", ... Numbers are printed with a fixed number of decimals (4 for
// boxes and scores, 6 for poses), so identical inputs give identical bytes.
#pragma once

#include <string>
#include <vector>

#include "cdkf/dataset/scene_sim.h"
#include "cdkf/status.h"

namespace cdkf::dataset {

std::string AgentName(int agent);

// Creates the folders below `dir` and writes one sequence's files.
Status WriteSimSequence(const std::string& dir, const SimOptions& options,
                        const SimSequence& sequence);

// Writes seqmap.txt and scene.json for the sequences written.
Status WriteSimIndex(const std::string& dir, const SimOptions& options,
                     const std::vector<SimSequence>& sequences);

// The 4x4 row-major homogeneous matrix of a planar transform in the sensor axes (x forward,
// y left, z up).
std::vector<double> Rigid2Matrix(const Rigid2& t);

}  // namespace cdkf::dataset
