#include "cdkf/tracker/cdkf_pipeline.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cdkf/assoc/disjoint_sets.h"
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

namespace {

// The stages on the workspace; the public functions below wrap them.

void ProjectToEgoInto(const std::vector<AgentFrame>& frame, std::vector<FrameBox>* boxes) {
  boxes->clear();
  for (size_t a = 0; a < frame.size(); ++a) {
    const AgentFrame& f = frame[a];
    for (size_t i = 0; i < f.detections.size(); ++i) {
      FrameBox b{f.detections[i], static_cast<int>(a), static_cast<int>(i)};
      b.det.box = f.ego_T_agent.Apply(b.det.box);
      boxes->push_back(b);
    }
  }
}

// Groups of ws->boxes into ws->group_begin / ws->group_members.
void MatchAcrossAgentsInto(double ciou_threshold, bool gating, PipelineWorkspace* ws) {
  const std::vector<FrameBox>& boxes = ws->boxes;
  const int n = static_cast<int>(boxes.size());
  DisjointSets sets(&ws->parent, n);
  int num_agents = 0;
  for (const FrameBox& b : boxes) num_agents = std::max(num_agents, b.agent + 1);
  std::vector<std::vector<int>>& of_agent = ws->of_agent;
  if (static_cast<int>(of_agent.size()) < num_agents)
    of_agent.resize(static_cast<size_t>(num_agents));
  for (int a = 0; a < num_agents; ++a) of_agent[a].clear();
  for (int i = 0; i < n; ++i) of_agent[boxes[i].agent].push_back(i);
  for (int a = 0; a < num_agents; ++a) {
    for (int b = a + 1; b < num_agents; ++b) {
      const auto& ia = of_agent[a];
      const auto& ib = of_agent[b];
      if (ia.empty() || ib.empty()) continue;
      if (gating) {
        std::vector<PreparedBox>& ba = ws->agent_a;
        std::vector<PreparedBox>& bb = ws->agent_b;
        ba.clear();
        bb.clear();
        for (int i : ia) ba.emplace_back(boxes[i].det.box);
        for (int i : ib) bb.emplace_back(boxes[i].det.box);
        CiouCandidates(ba, bb, ciou_threshold, false, &ws->pairs);
        SparseAssignment(static_cast<int>(ia.size()), static_cast<int>(ib.size()), ws->pairs,
                         std::numeric_limits<double>::quiet_NaN(), &ws->sparse, &ws->assigned);
        for (const Assignment& m : ws->assigned) sets.Union(ia[m.row], ib[m.col]);
        continue;
      }
      Eigen::MatrixXd cost(ia.size(), ib.size());
      for (size_t r = 0; r < ia.size(); ++r)
        for (size_t c = 0; c < ib.size(); ++c)
          cost(r, c) = -Ciou3d(boxes[ia[r]].det.box, boxes[ib[c]].det.box);
      for (const Assignment& m : LinearSumAssignment(cost)) {
        if (-cost(m.row, m.col) >= ciou_threshold) sets.Union(ia[m.row], ib[m.col]);
      }
    }
  }
  // Groups in order of their first box, each in increasing box order.
  GroupByRoot(n, n, [&](int i) { return sets.Find(i); }, &ws->group_of_root, &ws->group_of_box,
              &ws->next, &ws->group_begin, &ws->group_members);
}

// RefineWithLaplacian on ws->boxes with the groups in ws.
void RefineWithLaplacianInto(const LaplacianParams& params, PipelineWorkspace* ws) {
  std::vector<FrameBox>& boxes = ws->boxes;
  if (boxes.empty()) return;
  std::vector<Eigen::Vector3d>& points = ws->points;
  std::vector<int>& agent = ws->agent;
  points.clear();
  agent.clear();
  for (const FrameBox& b : boxes) {
    points.emplace_back(b.det.box.x, b.det.box.y, b.det.box.z);
    agent.push_back(b.agent);
  }
  // Anchors: every box of a cross-agent group at the group's confidence-weighted mean.
  std::vector<LaplacianAnchor>& anchors = ws->anchors;
  anchors.clear();
  const size_t num_groups = ws->group_begin.size() - 1;
  for (size_t gi = 0; gi < num_groups; ++gi) {
    const int* g = ws->group_members.data() + ws->group_begin[gi];
    const int g_size = ws->group_begin[gi + 1] - ws->group_begin[gi];
    if (g_size < 2) continue;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double weight = 0;
    for (int k = 0; k < g_size; ++k) {
      const int i = g[k];
      const double w = std::max(boxes[i].det.score, 1e-3);
      sum += w * points[i];
      weight += w;
    }
    const Eigen::Vector3d target = sum / weight;
    for (int k = 0; k < g_size; ++k) anchors.push_back({g[k], target});
  }
  if (anchors.empty()) return;  // no anchors: the refinement is the identity
  std::vector<Eigen::Vector3d>& refined = ws->refined;
  LaplacianRefine(points, agent, anchors, params, &ws->laplacian, &refined);
  for (size_t i = 0; i < boxes.size(); ++i) {
    Box3D& box = boxes[i].det.box;
    box.x = refined[i][0];
    box.y = refined[i][1];
    box.z = refined[i][2];
  }
}

void SelectRepresentativesInto(const std::vector<FrameBox>& boxes, double eps, int min_points,
                               bool boost, PipelineWorkspace* ws, std::vector<Detection>* out) {
  std::vector<Eigen::Vector3d>& points = ws->points;
  points.clear();
  for (const FrameBox& b : boxes) points.emplace_back(b.det.box.x, b.det.box.y, b.det.box.z);
  std::vector<int>& label = ws->labels;
  Dbscan(points, eps, min_points, &ws->dbscan, &label);
  int clusters = 0;
  for (int l : label) clusters = std::max(clusters, l + 1);
  std::vector<int>& best = ws->best;
  std::vector<int>& size = ws->size;
  best.assign(static_cast<size_t>(clusters), -1);
  size.assign(static_cast<size_t>(clusters), 0);
  out->clear();
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (label[i] == kDbscanNoise) {
      out->push_back(boxes[i].det);  // noise (min_points > 1) is kept as is, in input order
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
    out->push_back(d);
  }
}

}  // namespace

std::vector<FrameBox> ProjectToEgo(const std::vector<AgentFrame>& frame) {
  std::vector<FrameBox> boxes;
  ProjectToEgoInto(frame, &boxes);
  return boxes;
}

std::vector<std::vector<int>> MatchAcrossAgents(const std::vector<FrameBox>& boxes,
                                                double ciou_threshold, bool gating) {
  PipelineWorkspace ws;
  ws.boxes = boxes;
  MatchAcrossAgentsInto(ciou_threshold, gating, &ws);
  std::vector<std::vector<int>> groups(ws.group_begin.size() - 1);
  for (size_t g = 0; g < groups.size(); ++g)
    groups[g].assign(ws.group_members.begin() + ws.group_begin[g],
                     ws.group_members.begin() + ws.group_begin[g + 1]);
  return groups;
}

void RefineWithLaplacian(const std::vector<std::vector<int>>& groups,
                         const LaplacianParams& params, std::vector<FrameBox>* boxes) {
  PipelineWorkspace ws;
  ws.boxes = std::move(*boxes);
  ws.group_begin.assign(1, 0);
  for (const auto& g : groups) {
    ws.group_members.insert(ws.group_members.end(), g.begin(), g.end());
    ws.group_begin.push_back(static_cast<int>(ws.group_members.size()));
  }
  RefineWithLaplacianInto(params, &ws);
  *boxes = std::move(ws.boxes);
}

std::vector<Detection> SelectRepresentatives(const std::vector<FrameBox>& boxes, double eps,
                                             int min_points, bool boost) {
  PipelineWorkspace ws;
  std::vector<Detection> out;
  SelectRepresentativesInto(boxes, eps, min_points, boost, &ws, &out);
  return out;
}

CdkfPipeline::CdkfPipeline(const CdkfParams& params, int first_id)
    : params_(params), tracker_(params.tracker, first_id) {}

std::vector<TrackOutput> CdkfPipeline::Step(const std::vector<AgentFrame>& frame) {
  ProjectToEgoInto(frame, &ws_.boxes);
  if (params_.graph_fusion) {
    MatchAcrossAgentsInto(params_.cross_agent_ciou_threshold, params_.cross_agent_gating, &ws_);
    RefineWithLaplacianInto(params_.laplacian, &ws_);
  }
  measurements_.clear();
  if (params_.clustering) {
    SelectRepresentativesInto(ws_.boxes, params_.dbscan_eps, params_.dbscan_min_points,
                              params_.confidence_boost, &ws_, &measurements_);
  } else {
    for (const FrameBox& b : ws_.boxes) measurements_.push_back(b.det);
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
