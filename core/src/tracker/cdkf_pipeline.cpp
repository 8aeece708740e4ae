#include "cdkf/tracker/cdkf_pipeline.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/assoc/sparse_assignment.h"
#include "cdkf/check.h"
#include "cdkf/cluster/dbscan.h"
#include "cdkf/geometry/ciou.h"

namespace cdkf::tracker {

Box3D PlanarTransform::Apply(const Box3D& b) const {
  if (tx == 0 && tz == 0 && yaw == 0) return b;
  const double c = std::cos(yaw), s = std::sin(yaw);
  Box3D out = b;
  out.x = c * b.x - s * b.z + tx;
  out.z = s * b.x + c * b.z + tz;
  out.yaw = WrapAngleAb3dmot(b.yaw + yaw);
  return out;
}

std::vector<FrameBox> ProjectToEgo(const std::vector<AgentFrame>& frame) {
  std::vector<FrameBox> boxes;
  for (size_t a = 0; a < frame.size(); ++a) {
    const AgentFrame& f = frame[a];
    for (size_t i = 0; i < f.detections.size(); ++i) {
      FrameBox b{f.detections[i], static_cast<int>(a), static_cast<int>(i)};
      b.det.box = f.ego_T_agent.Apply(b.det.box);
      boxes.push_back(b);
    }
  }
  return boxes;
}

std::vector<std::vector<int>> MatchAcrossAgents(const std::vector<FrameBox>& boxes,
                                                double ciou_threshold, bool gating) {
  const int n = static_cast<int>(boxes.size());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  int num_agents = 0;
  for (const FrameBox& b : boxes) num_agents = std::max(num_agents, b.agent + 1);
  std::vector<std::vector<int>> of_agent(num_agents);
  for (int i = 0; i < n; ++i) of_agent[boxes[i].agent].push_back(i);
  for (int a = 0; a < num_agents; ++a) {
    for (int b = a + 1; b < num_agents; ++b) {
      const auto& ia = of_agent[a];
      const auto& ib = of_agent[b];
      if (ia.empty() || ib.empty()) continue;
      if (gating) {
        std::vector<Box3D> ba, bb;
        for (int i : ia) ba.push_back(boxes[i].det.box);
        for (int i : ib) bb.push_back(boxes[i].det.box);
        const std::vector<CandidatePair> pairs = CiouCandidates(ba, bb, ciou_threshold, false);
        for (const Assignment& m : SparseAssignment(static_cast<int>(ia.size()),
                                                    static_cast<int>(ib.size()), pairs))
          parent[find(ia[m.row])] = find(ib[m.col]);
        continue;
      }
      Eigen::MatrixXd cost(ia.size(), ib.size());
      for (size_t r = 0; r < ia.size(); ++r)
        for (size_t c = 0; c < ib.size(); ++c)
          cost(r, c) = -Ciou3d(boxes[ia[r]].det.box, boxes[ib[c]].det.box);
      for (const Assignment& m : LinearSumAssignment(cost)) {
        if (-cost(m.row, m.col) >= ciou_threshold) parent[find(ia[m.row])] = find(ib[m.col]);
      }
    }
  }
  // Groups in order of their first box.
  std::vector<int> group_of_root(n, -1);
  std::vector<std::vector<int>> groups;
  for (int i = 0; i < n; ++i) {
    const int r = find(i);
    if (group_of_root[r] < 0) {
      group_of_root[r] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[group_of_root[r]].push_back(i);
  }
  return groups;
}

void RefineWithLaplacian(const std::vector<std::vector<int>>& groups,
                         const LaplacianParams& params, std::vector<FrameBox>* boxes) {
  if (boxes->empty()) return;
  std::vector<Eigen::Vector3d> points;
  std::vector<int> agent;
  for (const FrameBox& b : *boxes) {
    points.emplace_back(b.det.box.x, b.det.box.y, b.det.box.z);
    agent.push_back(b.agent);
  }
  // Anchors: every box of a cross-agent group at the group's confidence-weighted mean.
  std::vector<LaplacianAnchor> anchors;
  for (const auto& g : groups) {
    if (g.size() < 2) continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double weight = 0;
    for (int i : g) {
      const double w = std::max((*boxes)[i].det.score, 1e-3);
      sum += w * points[i];
      weight += w;
    }
    const Eigen::Vector3d target = sum / weight;
    for (int i : g) anchors.push_back({i, target});
  }
  if (anchors.empty()) return;  // no anchors: the refinement is the identity
  const std::vector<Eigen::Vector3d> refined = LaplacianRefine(points, agent, anchors, params);
  for (size_t i = 0; i < boxes->size(); ++i) {
    Box3D& box = (*boxes)[i].det.box;
    box.x = refined[i][0];
    box.y = refined[i][1];
    box.z = refined[i][2];
  }
}

std::vector<Detection> SelectRepresentatives(const std::vector<FrameBox>& boxes, double eps,
                                             int min_points, bool boost) {
  std::vector<Eigen::Vector3d> points;
  for (const FrameBox& b : boxes) points.emplace_back(b.det.box.x, b.det.box.y, b.det.box.z);
  const std::vector<int> label = Dbscan(points, eps, min_points);
  int clusters = 0;
  for (int l : label) clusters = std::max(clusters, l + 1);
  std::vector<int> best(clusters, -1), size(clusters, 0);
  std::vector<Detection> out;
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (label[i] == kDbscanNoise) {
      out.push_back(boxes[i].det);  // noise (min_points > 1) is kept as is, in input order
      continue;
    }
    const int c = label[i];
    ++size[c];
    // Highest score wins; ties keep the earlier box (ego first).
    if (best[c] < 0 || boxes[i].det.score > boxes[best[c]].det.score) best[c] = static_cast<int>(i);
  }
  for (int c = 0; c < clusters; ++c) {
    Detection d = boxes[best[c]].det;
    if (boost && size[c] > 1) d.score = 1 - (1 - d.score) * (1 - d.score);
    out.push_back(d);
  }
  return out;
}

CdkfPipeline::CdkfPipeline(const CdkfParams& params, int first_id)
    : params_(params), tracker_(params.tracker, first_id) {}

std::vector<TrackOutput> CdkfPipeline::Step(const std::vector<AgentFrame>& frame) {
  std::vector<FrameBox> boxes = ProjectToEgo(frame);
  if (params_.graph_fusion) {
    const auto groups = MatchAcrossAgents(boxes, params_.cross_agent_ciou_threshold,
                                          params_.cross_agent_gating);
    RefineWithLaplacian(groups, params_.laplacian, &boxes);
  }
  measurements_.clear();
  if (params_.clustering) {
    measurements_ = SelectRepresentatives(boxes, params_.dbscan_eps, params_.dbscan_min_points,
                                          params_.confidence_boost);
  } else {
    for (const FrameBox& b : boxes) measurements_.push_back(b.det);
  }
  return tracker_.Step(measurements_);
}

std::vector<std::vector<TrackOutput>> TrackSequence(const CdkfParams& params,
                                                    const AgentFrames& per_agent, int* next_id) {
  const size_t num_frames = per_agent.empty() ? 0 : per_agent[0].size();
  for (const auto& agent : per_agent) CDKF_CHECK(agent.size() == num_frames);
  CdkfPipeline pipeline(params, *next_id);
  std::vector<std::vector<TrackOutput>> out(num_frames);
  std::vector<AgentFrame> frame(per_agent.size());
  for (size_t f = 0; f < num_frames; ++f) {
    for (size_t a = 0; a < per_agent.size(); ++a) frame[a].detections = per_agent[a][f];
    out[f] = pipeline.Step(frame);
  }
  *next_id = pipeline.next_id();
  return out;
}

}  // namespace cdkf::tracker
