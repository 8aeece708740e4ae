#include "cdkf/server/frames.h"

#include <cmath>

#include "cdkf/dataset/kitti_io.h"

namespace cdkf::server {

Result<ValidFrames> ValidateFrames(std::vector<FrameInput> frames) {
  for (size_t i = 0; i < frames.size(); ++i) {
    const FrameInput& f = frames[i];
    // The field names of errors, built only for an error: a batch has hundreds of boxes.
    const auto frame_at = [&] { return "frames[" + std::to_string(i) + "]"; };
    const auto det_at = [&](size_t a, size_t d) {
      return frame_at() + ".agents[" + std::to_string(a) + "].detections[" + std::to_string(d) +
             "]";
    };
    if (f.sequence.empty()) return Status::InvalidArgument(frame_at() + ".sequence: empty");
    if (f.agents.empty()) return Status::InvalidArgument(frame_at() + ".agents: no agent");
    if (!std::isfinite(f.timestamp)) {
      return Status::InvalidArgument(frame_at() + ".timestamp: not finite");
    }
    for (size_t a = 0; a < f.agents.size(); ++a) {
      const tracker::PlanarTransform& t = f.agents[a].ego_T_agent;
      if (!std::isfinite(t.tx) || !std::isfinite(t.tz) || !std::isfinite(t.yaw)) {
        return Status::InvalidArgument(frame_at() + ".agents[" + std::to_string(a) +
                                       "].ego_T_agent: not finite");
      }
      for (size_t d = 0; d < f.agents[a].detections.size(); ++d) {
        const tracker::Detection& det = f.agents[a].detections[d];
        Result<Box3D> box = Box3D::Make(det.box.x, det.box.y, det.box.z, det.box.l, det.box.w,
                                        det.box.h, det.box.yaw);
        if (!box.ok()) {
          return Status::InvalidArgument(det_at(a, d) + ".box: " + box.status().message());
        }
        CDKF_RETURN_IF_ERROR(dataset::CheckResultSize(*box, det_at(a, d) + ".box"));
        if (!(det.score >= 0 && det.score <= 1)) {
          return Status::InvalidArgument(det_at(a, d) + ".score: " + std::to_string(det.score) +
                                         " is outside [0, 1]");
        }
      }
    }
    for (size_t g = 0; g < f.ground_truth.size(); ++g) {
      const Box3D& b = f.ground_truth[g].box;
      if (!Box3D::Make(b.x, b.y, b.z, b.l, b.w, b.h, b.yaw).ok()) {
        return Status::InvalidArgument(frame_at() + ".ground_truth[" + std::to_string(g) +
                                       "].box: invalid box");
      }
    }
  }
  return ValidFrames(std::move(frames));
}

}  // namespace cdkf::server
