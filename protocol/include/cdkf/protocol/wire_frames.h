// Wire frames from a data set on disk: the transport::Frames that `cdkf submit` sends for the
// detection folders of its agents, a seqmap and (optionally) a label folder, and their cut into
// FrameBatches. One function for the client and for cdkf_service_bench, so that the benchmark
// measures exactly the payload the client sends. Pure functions of their inputs and the files;
// safe to call from any thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cdkf/dataset/agent_delay.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/status.h"
#include "cdkf/transport/dds.h"

namespace cdkf::protocol {

// One agent's detections: `dir` holds AB3DMOT/KITTI tracking files <sequence>.txt.
struct WireAgent {
  std::string name;  // its name on the wire (AgentFrame::agent); the first agent is the ego
  std::string dir;
};

// Every frame of every seqmap entry, in seqmap order: per frame one AgentFrame per agent (in the
// order given, detections already in the ego frame, so ego_T_agent is the identity), timestamp
// 0.1 s * frame number, and with `labels_dir` non-empty the ground truth of
// labels_dir/<sequence>.txt ("dontcare" boxes left out; has_ground_truth set even for a frame
// without boxes). Errors are those of the dataset readers and name the file and line. With
// `delays`, the late agents' boxes are those their link delivers (dataset::ApplyAgentDelays at
// the timestamps' 0.1 s, drawn from `seed`), each AgentFrame with its age, as cdkf track
// --agent-delay / --agent-latency replays them.
Result<std::vector<transport::Frame>> BuildWireFrames(
    const std::vector<WireAgent>& agents, const std::vector<dataset::SeqmapEntry>& seqmap,
    const std::string& labels_dir, const std::vector<dataset::AgentDelay>& delays = {},
    uint64_t seed = 1);

// The time between two frames on the wire [s]: Frame::timestamp is this times the frame number.
inline constexpr double kWireFramePeriod = 0.1;

// The frames of one seqmap entry as BuildWireFrames makes them, from detections already read
// (frames[a][f]: agent a's boxes of frame entry.first + f, in the ego frame) and, where known, the
// entry's ground truth (`labels`, a label file's objects; nullptr: none), appended to *out; with
// `ages` (as TrackSequence takes them), each AgentFrame's age.
void AppendWireFrames(const std::vector<std::string>& agent_names,
                      const dataset::SeqmapEntry& entry, const tracker::AgentFrames& frames,
                      const std::vector<eval::TrackingObject>* labels,
                      std::vector<transport::Frame>* out, const tracker::AgentAges* ages = nullptr);

// `frames` cut into batches of `batch_frames` frames (the last one may be shorter), numbered
// first_batch, first_batch + 1, ... and addressed to `run_id`.
// REQUIRES: batch_frames >= 1.
std::vector<transport::FrameBatch> CutIntoBatches(std::vector<transport::Frame> frames,
                                                  int batch_frames, int64_t first_batch,
                                                  int64_t run_id);

}  // namespace cdkf::protocol
