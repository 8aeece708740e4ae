#include "payload.h"

#include <algorithm>
#include <filesystem>

#include "cdkf/protocol/wire_frames.h"
#include "cdkf/server/dds_frontend.h"
#include "cdkf/storage/input_codec.h"
#include "options.h"

namespace cdkf::bench {

namespace fs = std::filesystem;

Payload LoadPayload(const std::string& dir, int batch_frames) {
  Payload p;
  p.dir = dir;
  const fs::path det = fs::path(dir) / "detection";
  if (!fs::is_directory(det / "ego")) Die(dir + ": no detection/ego folder");
  p.agent_names.push_back("ego");
  std::vector<std::string> others;
  for (const auto& e : fs::directory_iterator(det))
    if (e.is_directory() && e.path().filename() != "ego") others.push_back(e.path().filename());
  std::sort(others.begin(), others.end());
  p.agent_names.insert(p.agent_names.end(), others.begin(), others.end());
  std::vector<std::string> dirs;
  std::vector<protocol::WireAgent> agents;
  for (const auto& n : p.agent_names) {
    dirs.push_back((det / n).string());
    agents.push_back({n, dirs.back()});
  }
  auto seqmap = dataset::ReadSeqmap((fs::path(dir) / "seqmap.txt").string());
  if (!seqmap.ok()) Die(seqmap.status().ToString());
  p.seqmap = *seqmap;
  for (const auto& e : p.seqmap) {
    auto frames = dataset::ReadAgentFrames(dirs, e);
    if (!frames.ok()) Die(frames.status().ToString());
    p.agents.push_back(*frames);
  }
  const fs::path labels = fs::path(dir) / "label";
  auto wire =
      protocol::BuildWireFrames(agents, p.seqmap, fs::is_directory(labels) ? labels.string() : "");
  if (!wire.ok()) Die(wire.status().ToString());
  p.frames = static_cast<int64_t>(wire->size());
  for (const transport::Frame& f : *wire) {
    for (const transport::AgentFrame& a : f.agents)
      p.detections += static_cast<int64_t>(a.detections.size());
    p.gt_boxes += static_cast<int64_t>(f.ground_truth.size());
  }
  p.batches = protocol::CutIntoBatches(std::move(wire).value(), batch_frames, 0, 0);
  for (const transport::FrameBatch& b : p.batches) {
    Result<server::ValidFrames> frames = server::FramesFromWire(b);
    if (!frames.ok()) Die("batch " + std::to_string(b.batch) + ": " + frames.status().message());
    p.inputs.push_back(std::move(*frames));
    p.encoded.push_back(storage::EncodeInput(p.inputs.back().frames()));
  }
  return p;
}

}  // namespace cdkf::bench
