#include "cdkf/protocol/wire_frames.h"

#include <utility>

#include "cdkf/check.h"

namespace cdkf::protocol {

void AppendWireFrames(const std::vector<std::string>& agent_names, const dataset::SeqmapEntry& e,
                      const tracker::AgentFrames& frames,
                      const std::vector<eval::TrackingObject>* labels,
                      std::vector<transport::Frame>* out, const tracker::AgentAges* ages) {
  std::vector<std::vector<const eval::TrackingObject*>> gt(e.num_frames());
  if (labels != nullptr) {
    for (const auto& o : *labels)
      if (o.frame >= e.first && o.frame <= e.last) gt[o.frame - e.first].push_back(&o);
  }
  for (int f = 0; f < e.num_frames(); ++f) {
    transport::Frame fr;
    fr.sequence = e.name;
    fr.frame = e.first + f;
    fr.timestamp = kWireFramePeriod * fr.frame;
    for (size_t ag = 0; ag < agent_names.size(); ++ag) {
      transport::AgentFrame af;
      af.agent = agent_names[ag];
      af.ego_T_agent = {1, 0, 0, 0, 0, 1, 0, 0,
                        0, 0, 1, 0, 0, 0, 0, 1};  // already in the ego frame
      for (const auto& d : frames[ag][f]) af.detections.push_back({d.box, d.score, d.type});
      if (ages != nullptr && ag < ages->size() && !(*ages)[ag].empty()) af.age = (*ages)[ag][f];
      fr.agents.push_back(std::move(af));
    }
    fr.has_ground_truth = labels != nullptr;
    for (const eval::TrackingObject* o : gt[f])
      if (o->type != "dontcare") fr.ground_truth.push_back({o->box, o->track_id, o->type});
    out->push_back(std::move(fr));
  }
}

Result<std::vector<transport::Frame>> BuildWireFrames(
    const std::vector<WireAgent>& agents, const std::vector<dataset::SeqmapEntry>& seqmap,
    const std::string& labels_dir, const std::vector<dataset::AgentDelay>& delays, uint64_t seed) {
  std::vector<std::string> dirs, names;
  for (const WireAgent& a : agents) {
    dirs.push_back(a.dir);
    names.push_back(a.name);
  }
  std::vector<transport::Frame> all_frames;
  for (const auto& e : seqmap) {
    CDKF_ASSIGN_OR_RETURN(tracker::AgentFrames frames, dataset::ReadAgentFrames(dirs, e));
    tracker::AgentAges ages;
    if (!delays.empty()) {
      dataset::ApplyAgentDelays(delays, names, kWireFramePeriod, seed, e.name, &frames, &ages);
    }
    std::vector<eval::TrackingObject> labels;
    if (!labels_dir.empty()) {
      CDKF_ASSIGN_OR_RETURN(labels, dataset::ReadTrackingFile(labels_dir + "/" + e.name + ".txt",
                                                              dataset::TrackingFileKind::kLabels));
    }
    AppendWireFrames(names, e, frames, labels_dir.empty() ? nullptr : &labels, &all_frames, &ages);
  }
  return all_frames;
}

std::vector<transport::FrameBatch> CutIntoBatches(std::vector<transport::Frame> frames,
                                                  int batch_frames, int64_t first_batch,
                                                  int64_t run_id) {
  CDKF_CHECK(batch_frames >= 1);
  std::vector<transport::FrameBatch> batches;
  for (transport::Frame& f : frames) {
    if (batches.empty() || static_cast<int>(batches.back().frames.size()) >= batch_frames) {
      batches.emplace_back();
      batches.back().run_id = run_id;
      batches.back().batch = first_batch + static_cast<int64_t>(batches.size()) - 1;
    }
    batches.back().frames.push_back(std::move(f));
  }
  return batches;
}

}  // namespace cdkf::protocol
