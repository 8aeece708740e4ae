#include "cdkf/server/wire_adapter.h"

#include <cctype>
#include <cmath>

#include "cdkf/dataset/kitti_io.h"

namespace cdkf::server {

namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The longest agent name and ground-truth class name a frame may carry [bytes].
constexpr size_t kMaxAgentName = 128;
constexpr size_t kMaxTypeName = 64;

// What ValidFrames needs beyond ValidateFrameBatch and ValidatePoses: an agent in every frame,
// scores in [0, 1], sizes a result file can carry, and bounded names.
Status CheckAgentsScoresAndNames(const transport::FrameBatch& batch) {
  for (size_t i = 0; i < batch.frames.size(); ++i) {
    const transport::Frame& f = batch.frames[i];
    const auto frame_at = [&] { return "frames[" + std::to_string(i) + "]"; };
    if (f.agents.empty()) return Status::InvalidArgument(frame_at() + ".agents: no agent");
    for (size_t a = 0; a < f.agents.size(); ++a) {
      const auto agent_at = [&] { return frame_at() + ".agents[" + std::to_string(a) + "]"; };
      if (f.agents[a].agent.size() > kMaxAgentName) {
        return Status::InvalidArgument(agent_at() +
                                       ".agent: " + std::to_string(f.agents[a].agent.size()) +
                                       " bytes, the limit is " + std::to_string(kMaxAgentName));
      }
      for (size_t d = 0; d < f.agents[a].detections.size(); ++d) {
        const auto det_at = [&] { return agent_at() + ".detections[" + std::to_string(d) + "]"; };
        const double score = f.agents[a].detections[d].score;
        if (!(score >= 0 && score <= 1)) {
          return Status::InvalidArgument(det_at() + ".score: " + std::to_string(score) +
                                         " is outside [0, 1]");
        }
        CDKF_RETURN_IF_ERROR(
            dataset::CheckResultSize(f.agents[a].detections[d].box, det_at() + ".box"));
      }
    }
    for (size_t g = 0; g < f.ground_truth.size(); ++g) {
      if (f.ground_truth[g].type.size() > kMaxTypeName) {
        return Status::InvalidArgument(frame_at() + ".ground_truth[" + std::to_string(g) +
                                       "].type: " + std::to_string(f.ground_truth[g].type.size()) +
                                       " bytes, the limit is " + std::to_string(kMaxTypeName));
      }
    }
  }
  return Status::Ok();
}

}  // namespace

tracker::PlanarTransform ToPlanar(const std::array<double, 16>& m) {
  // Sensor axes x forward, y left, z up; Box3D's ground plane is (x, z) with z = sensor y.
  return tracker::PlanarTransform{m[3], m[7], std::atan2(m[4], m[0])};
}

Status ValidatePoses(const transport::FrameBatch& batch) {
  constexpr double kTol = 1e-6;
  for (size_t i = 0; i < batch.frames.size(); ++i)
    for (size_t a = 0; a < batch.frames[i].agents.size(); ++a) {
      const auto& m = batch.frames[i].agents[a].ego_T_agent;
      const double c = m[0], s = m[4];
      const bool rigid = std::abs(c * c + s * s - 1) < kTol && std::abs(m[1] + s) < kTol &&
                         std::abs(m[5] - c) < kTol && std::abs(m[2]) < kTol &&
                         std::abs(m[6]) < kTol && std::abs(m[8]) < kTol && std::abs(m[9]) < kTol &&
                         std::abs(m[10] - 1) < kTol && std::abs(m[12]) < kTol &&
                         std::abs(m[13]) < kTol && std::abs(m[14]) < kTol &&
                         std::abs(m[15] - 1) < kTol;
      if (!rigid) {
        return Status::InvalidArgument(
            "frames[" + std::to_string(i) + "].agents[" + std::to_string(a) + "] (" +
            batch.frames[i].agents[a].agent +
            ").ego_T_agent: not a rigid transform about the vertical axis");
      }
    }
  return Status::Ok();
}

Result<ValidFrames> FramesFromWire(const transport::FrameBatch& batch) {
  CDKF_RETURN_IF_ERROR(transport::ValidateFrameBatch(batch));
  CDKF_RETURN_IF_ERROR(ValidatePoses(batch));
  CDKF_RETURN_IF_ERROR(CheckAgentsScoresAndNames(batch));
  std::vector<FrameInput> out;
  out.reserve(batch.frames.size());
  for (const transport::Frame& f : batch.frames) {
    FrameInput in;
    in.sequence = f.sequence;
    in.frame = f.frame;
    in.timestamp = f.timestamp;
    for (const transport::AgentFrame& a : f.agents) {
      tracker::AgentFrame af;
      af.ego_T_agent = ToPlanar(a.ego_T_agent);
      af.age = a.age;
      af.detections.reserve(a.detections.size());
      for (const transport::Detection& d : a.detections) {
        tracker::Detection det;
        det.box = d.box;
        det.score = d.score;
        det.type = d.type;
        af.detections.push_back(det);
      }
      in.agents.push_back(std::move(af));
    }
    in.has_ground_truth = f.has_ground_truth;
    for (const transport::GtBox& g : f.ground_truth) {
      eval::TrackingObject o;
      o.frame = f.frame;
      o.track_id = g.id;
      o.type = Lower(g.type.empty() ? "car" : g.type);
      o.box = g.box;
      in.ground_truth.push_back(o);
    }
    out.push_back(std::move(in));
  }
  // Everything ValidFrames promises has been checked above, on the wire values.
  return ValidFrames(std::move(out));
}

}  // namespace cdkf::server
