// Graph-Laplacian fusion on synthetic scenes with a known localization error between agents:
// the refined centroids of cross-agent matches are closer to the ground truth than the raw
// projected detections. Prints the measured errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/scene_sim.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf::dataset {
namespace {

struct Errors {
  double before = 0, after = 0;  // mean BEV centre error of matched detections [m]
  int n = 0;
};

Errors MeasureFusion(const std::string& profile_name, double pose_sigma_xy, uint64_t seed) {
  SimOptions o;
  o.sequences = 3;
  o.frames = 60;
  o.agents = 2;
  o.seed = seed;
  o.profile_name = profile_name;
  o.profile = *ProfileByName(profile_name);
  o.profile.pose_sigma_xy = pose_sigma_xy;
  const tracker::CdkfParams params = *PresetByName("graph-dbscan");
  Errors e;
  for (int q = 0; q < o.sequences; ++q) {
    const SimSequence s = *SimulateSequence(o, q);
    for (const SimFrame& f : s.frames) {
      std::map<int, const SimLabel*> truth;
      for (const SimLabel& l : f.labels) truth[l.id] = &l;
      std::vector<tracker::AgentFrame> frame(o.agents);
      std::vector<std::vector<int>> gt_of(o.agents);
      for (int a = 0; a < o.agents; ++a)
        for (const SimDetection& d : f.detections_ego[a]) {
          tracker::Detection det;
          det.box = d.box;
          det.score = d.score;
          frame[a].detections.push_back(det);
          gt_of[a].push_back(d.gt_id);
        }
      std::vector<tracker::FrameBox> boxes = tracker::ProjectToEgo(frame);
      const std::vector<tracker::FrameBox> raw = boxes;
      const auto groups = tracker::MatchAcrossAgents(boxes, params.cross_agent_ciou_threshold);
      tracker::RefineWithLaplacian(groups, params.laplacian, &boxes);
      for (const auto& g : groups) {
        if (g.size() < 2) continue;
        for (int i : g) {
          const int id = gt_of[boxes[i].agent][boxes[i].index];
          const auto it = truth.find(id);
          if (id < 0 || it == truth.end()) continue;
          const Box3D& t = it->second->box;
          e.before += std::hypot(raw[i].det.box.x - t.x, raw[i].det.box.z - t.z);
          e.after += std::hypot(boxes[i].det.box.x - t.x, boxes[i].det.box.z - t.z);
          ++e.n;
        }
      }
    }
  }
  e.before /= e.n;
  e.after /= e.n;
  return e;
}

TEST(FusionSyntheticTest, LaplacianRefinementReducesCentroidErrorUnderPoseError) {
  for (double sigma : {0.25, 0.5, 1.0}) {
    const Errors e = MeasureFusion("v2v4real", sigma, 3);
    std::printf("pose sigma %.2f m: %d matched detections, mean centre error %.3f m -> %.3f m\n",
                sigma, e.n, e.before, e.after);
    ASSERT_GT(e.n, 500);
    EXPECT_LT(e.after, e.before) << "pose sigma " << sigma;
  }
}

}  // namespace
}  // namespace cdkf::dataset
