#include "cdkf/tracker/cdkf_pipeline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>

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

double CentreMahalanobis2(const Detection& a, const Detection& b) {
  const double d[3] = {a.box.x - b.box.x, a.box.y - b.box.y, a.box.z - b.box.z};
  double m = 0;
  for (int k = 0; k < 3; ++k) {
    const double v = a.sigma[k] * a.sigma[k] + b.sigma[k] * b.sigma[k];
    m += d[k] * d[k] / v;
  }
  return m;
}

// The header's PipelineWorkspace: the stages' buffers and the current frame's results.
struct PipelineWorkspace {
  std::vector<FrameBox> boxes;  // the frame's boxes in the ego frame (refined in place)
  // The output policy's state: the ids that reached the confidence threshold
  // (hold_until_confirmed).
  std::unordered_set<int> confirmed;
  // Groups of MatchAcrossAgents: group g is group_members[group_begin[g] .. group_begin[g + 1]).
  std::vector<int> group_begin, group_members;
  // MatchAcrossAgents.
  std::vector<int> parent, group_of_root, group_of_box, next;
  std::vector<std::vector<int>> of_agent;
  std::vector<PreparedBox> agent_a, agent_b;
  std::vector<CandidatePair> pairs;
  std::vector<Assignment> assigned;
  SparseAssignmentWorkspace sparse;
  // RefineWithLaplacian.
  std::vector<Eigen::Vector3d> points, refined;
  std::vector<int> agent;
  std::vector<LaplacianAnchor> anchors;
  LaplacianWorkspace laplacian;
  // SelectRepresentatives.
  std::vector<int> labels, cluster_begin, cluster_fill, order;  // clusters' members in order
  std::vector<int> seed_of, member_group, grouped;  // the consistency split of the clusters
  std::vector<std::vector<Detection>> per_agent;    // cascade: each agent's boxes
  std::vector<Detection*> late;                     // CompensateLatency: one agent's boxes
  std::vector<TrackKinematics> kinematics;          // CompensateLatency: the tracker's tracks
  DbscanWorkspace dbscan;
};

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

// The expected squared centre error of a box (the best-localized rule's key).
double CentreVariance(const Detection& d) { return d.sigma.head<3>().squaredNorm(); }

// True when two boxes may be one object under the gate (0: no gate).
bool Consistent(const Detection& a, const Detection& b, double gate) {
  return gate <= 0 || CentreMahalanobis2(a, b) <= gate;
}

// The best-localized of boxes[members[0 .. n)]; ties keep the earlier member.
int BestLocalized(const std::vector<FrameBox>& boxes, const int* members, int n) {
  int best = members[0];
  for (int k = 1; k < n; ++k)
    if (CentreVariance(boxes[members[k]].det) < CentreVariance(boxes[best].det)) best = members[k];
  return best;
}

// The per-axis inverse-variance-weighted mean of the members' centres; *weight gets the summed
// weights (1 / the fused variance).
Eigen::Vector3d InverseVarianceCentre(const std::vector<FrameBox>& boxes, const int* members, int n,
                                      Eigen::Vector3d* weight) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  *weight = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    const Detection& m = boxes[members[k]].det;
    const Eigen::Vector3d w(m.sigma.head<3>().array().square().inverse());
    sum += w.cwiseProduct(Eigen::Vector3d(m.box.x, m.box.y, m.box.z));
    *weight += w;
  }
  return sum.cwiseQuotient(*weight);
}

// Groups of ws->boxes into ws->group_begin / ws->group_members.
void MatchAcrossAgentsInto(double ciou_threshold, bool gating, double consistency_gate,
                           PipelineWorkspace* ws) {
  std::vector<FrameBox>& boxes = ws->boxes;
  const int n = static_cast<int>(boxes.size());
  DisjointSets sets(&ws->parent, n);
  // A match is one object when the gate agrees; else the less precise box is disputed.
  auto Join = [&](int i, int j) {
    if (Consistent(boxes[i].det, boxes[j].det, consistency_gate)) {
      sets.Union(i, j);
      return;
    }
    const int pair[2] = {i, j};
    boxes[BestLocalized(boxes, pair, 2) == i ? j : i].disputed = true;
  };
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
        for (const Assignment& m : ws->assigned) Join(ia[m.row], ib[m.col]);
        continue;
      }
      Eigen::MatrixXd cost(ia.size(), ib.size());
      for (size_t r = 0; r < ia.size(); ++r)
        for (size_t c = 0; c < ib.size(); ++c)
          cost(r, c) = -Ciou3d(boxes[ia[r]].det.box, boxes[ib[c]].det.box);
      for (const Assignment& m : LinearSumAssignment(cost)) {
        if (-cost(m.row, m.col) >= ciou_threshold) Join(ia[m.row], ib[m.col]);
      }
    }
  }
  // Groups in order of their first box, each in increasing box order.
  GroupByRoot(
      n, n, [&](int i) { return sets.Find(i); }, &ws->group_of_root, &ws->group_of_box, &ws->next,
      &ws->group_begin, &ws->group_members);
}

// RefineWithLaplacian on ws->boxes with the groups in ws.
void RefineWithLaplacianInto(const LaplacianParams& params, AnchorWeighting weighting,
                             PipelineWorkspace* ws) {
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
  // Anchors: every box of a cross-agent group at the group's weighted mean (by confidence, or
  // per axis by inverse variance).
  std::vector<LaplacianAnchor>& anchors = ws->anchors;
  anchors.clear();
  const size_t num_groups = ws->group_begin.size() - 1;
  for (size_t gi = 0; gi < num_groups; ++gi) {
    const int* g = ws->group_members.data() + ws->group_begin[gi];
    const int g_size = ws->group_begin[gi + 1] - ws->group_begin[gi];
    if (g_size < 2) continue;
    Eigen::Vector3d target;
    if (weighting == AnchorWeighting::kBestLocalized) {
      target = points[BestLocalized(boxes, g, g_size)];
    } else if (weighting == AnchorWeighting::kInverseVariance) {
      Eigen::Vector3d weight;
      target = InverseVarianceCentre(boxes, g, g_size, &weight);
    } else {
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      double weight = 0;
      for (int k = 0; k < g_size; ++k) {
        const int i = g[k];
        const double w = std::max(boxes[i].det.score, 1e-3);
        sum += w * points[i];
        weight += w;
      }
      target = sum / weight;
    }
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

// The representative of the members members[0 .. n) of one group, by the rule; its score is
// the members' highest, boosted when there are several.
Detection Representative(const std::vector<FrameBox>& boxes, const int* members, int n,
                         const CdkfParams& params) {
  // The most confident box (ties: the earlier, ego first) and the highest score.
  int most_confident = members[0];
  for (int k = 1; k < n; ++k)
    if (boxes[members[k]].det.score > boxes[most_confident].det.score) most_confident = members[k];
  const double top_score = boxes[most_confident].det.score;
  Detection d = boxes[params.representative == RepresentativeRule::kHighestScore
                          ? most_confident
                          : BestLocalized(boxes, members, n)]
                    .det;
  if (params.representative == RepresentativeRule::kFused && n > 1) {
    Eigen::Vector3d weight;
    const Eigen::Vector3d centre = InverseVarianceCentre(boxes, members, n, &weight);
    d.box.x = centre[0];
    d.box.y = centre[1];
    d.box.z = centre[2];
    d.sigma.head<3>() = weight.cwiseInverse().cwiseSqrt();
  }
  d.score = top_score;
  if (params.confidence_boost && n > 1) d.score = 1 - (1 - d.score) * (1 - d.score);
  bool disputed = true;
  for (int k = 0; k < n && disputed; ++k) disputed = boxes[members[k]].disputed;
  if (disputed) d.score *= params.disputed_score_factor;
  // The distinct agents among the members (a handful: a quadratic scan is the cheapest).
  d.agents = 0;
  for (int k = 0; k < n; ++k) {
    bool first = true;
    for (int j = 0; j < k && first; ++j) first = boxes[members[j]].agent != boxes[members[k]].agent;
    d.agents += first ? 1 : 0;
  }
  return d;
}

void SelectRepresentativesInto(std::vector<FrameBox>& boxes, const CdkfParams& params,
                               PipelineWorkspace* ws, std::vector<Detection>* out) {
  std::vector<Eigen::Vector3d>& points = ws->points;
  points.clear();
  for (const FrameBox& b : boxes) points.emplace_back(b.det.box.x, b.det.box.y, b.det.box.z);
  std::vector<int>& label = ws->labels;
  Dbscan(points, params.dbscan_eps, params.dbscan_min_points, &ws->dbscan, &label);
  int clusters = 0;
  for (int l : label) clusters = std::max(clusters, l + 1);
  out->clear();
  // The members of each cluster in input order: cluster c is order[begin[c] .. begin[c + 1]).
  std::vector<int>& begin = ws->cluster_begin;
  begin.assign(static_cast<size_t>(clusters) + 1, 0);
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (label[i] == kDbscanNoise) {  // noise (min_points > 1): a group of its own, in input order
      const int member = static_cast<int>(i);
      out->push_back(Representative(boxes, &member, 1, params));
      continue;
    }
    ++begin[label[i] + 1];
  }
  for (int c = 0; c < clusters; ++c) begin[c + 1] += begin[c];
  std::vector<int>& order = ws->order;
  order.assign(static_cast<size_t>(begin[clusters]), -1);
  std::vector<int>& fill = ws->cluster_fill;
  fill.assign(begin.begin(), begin.end() - 1);
  for (size_t i = 0; i < boxes.size(); ++i)
    if (label[i] != kDbscanNoise) order[fill[label[i]]++] = static_cast<int>(i);
  for (int c = 0; c < clusters; ++c) {
    int* members = order.data() + begin[c];
    const int n = begin[c + 1] - begin[c];
    if (params.consistency_gate <= 0 || n == 1) {
      out->push_back(Representative(boxes, members, n, params));
      continue;
    }
    // Split the cluster into groups that agree: members by increasing expected error (ties in
    // input order), each joining the first group whose seed (its best-localized box) it is
    // consistent with, else seeding a group of its own.
    std::stable_sort(members, members + n, [&](int a, int b) {
      return CentreVariance(boxes[a].det) < CentreVariance(boxes[b].det);
    });
    std::vector<int>& seed_of = ws->seed_of;     // the groups' seeds
    std::vector<int>& group = ws->member_group;  // each member's group
    seed_of.clear();
    group.assign(static_cast<size_t>(n), -1);
    for (int k = 0; k < n; ++k) {
      for (size_t g = 0; g < seed_of.size() && group[k] < 0; ++g)
        if (Consistent(boxes[members[k]].det, boxes[seed_of[g]].det, params.consistency_gate))
          group[k] = static_cast<int>(g);
      if (group[k] < 0) {
        group[k] = static_cast<int>(seed_of.size());
        seed_of.push_back(members[k]);
      }
      if (group[k] > 0) boxes[members[k]].disputed = true;  // apart from the cluster's best
    }
    // Each group's members back in input order, then its representative.
    std::vector<int>& grouped = ws->grouped;
    for (size_t g = 0; g < seed_of.size(); ++g) {
      grouped.clear();
      for (int k = 0; k < n; ++k)
        if (group[k] == static_cast<int>(g)) grouped.push_back(members[k]);
      std::sort(grouped.begin(), grouped.end());
      out->push_back(
          Representative(boxes, grouped.data(), static_cast<int>(grouped.size()), params));
    }
  }
}

}  // namespace

std::vector<FrameBox> ProjectToEgo(const std::vector<AgentFrame>& frame) {
  std::vector<FrameBox> boxes;
  ProjectToEgoInto(frame, &boxes);
  return boxes;
}

void AssignErrors(const DetectionErrorModel& model, const std::vector<AgentFrame>& frame,
                  std::vector<FrameBox>* boxes) {
  for (FrameBox& b : *boxes) {
    const Box3D& local = frame[b.agent].detections[b.index].box;
    const double range = std::hypot(local.x, local.z);
    b.det.sigma = model.Sigma(b.agent, range, b.det.score, b.det.box);
  }
}

std::vector<std::vector<int>> MatchAcrossAgents(const std::vector<FrameBox>& boxes,
                                                double ciou_threshold, bool gating,
                                                double consistency_gate) {
  PipelineWorkspace ws;
  ws.boxes = boxes;
  MatchAcrossAgentsInto(ciou_threshold, gating, consistency_gate, &ws);
  std::vector<std::vector<int>> groups(ws.group_begin.size() - 1);
  for (size_t g = 0; g < groups.size(); ++g)
    groups[g].assign(ws.group_members.begin() + ws.group_begin[g],
                     ws.group_members.begin() + ws.group_begin[g + 1]);
  return groups;
}

void RefineWithLaplacian(const std::vector<std::vector<int>>& groups, const LaplacianParams& params,
                         std::vector<FrameBox>* boxes, AnchorWeighting weighting) {
  PipelineWorkspace ws;
  ws.boxes = std::move(*boxes);
  ws.group_begin.assign(1, 0);
  for (const auto& g : groups) {
    ws.group_members.insert(ws.group_members.end(), g.begin(), g.end());
    ws.group_begin.push_back(static_cast<int>(ws.group_members.size()));
  }
  RefineWithLaplacianInto(params, weighting, &ws);
  *boxes = std::move(ws.boxes);
}

std::vector<Detection> SelectRepresentatives(const std::vector<FrameBox>& boxes, double eps,
                                             int min_points, bool boost) {
  CdkfParams params;
  params.dbscan_eps = eps;
  params.dbscan_min_points = min_points;
  params.confidence_boost = boost;
  return SelectRepresentatives(boxes, params);
}

std::vector<Detection> SelectRepresentatives(const std::vector<FrameBox>& boxes,
                                             const CdkfParams& params) {
  PipelineWorkspace ws;
  ws.boxes = boxes;
  std::vector<Detection> out;
  SelectRepresentativesInto(ws.boxes, params, &ws, &out);
  return out;
}

CdkfPipeline::CdkfPipeline(const CdkfParams& params, int first_id)
    : params_(params),
      tracker_(params.tracker, first_id),
      ws_(std::make_unique<PipelineWorkspace>()),
      compensator_(params.latency) {
  CDKF_CHECK(!params_.cascade || params_.tracker.motion == MotionModel::kConstantVelocity);
  const bool needs_model = params_.anchor_weighting == AnchorWeighting::kInverseVariance ||
                           params_.representative != RepresentativeRule::kHighestScore ||
                           params_.consistency_gate > 0 || params_.tracker.per_detection_noise ||
                           (params_.tracker.learned && params_.tracker.learned->NoiseInput());
  CDKF_CHECK(!needs_model || params_.error_model);
}

CdkfPipeline::~CdkfPipeline() = default;
CdkfPipeline::CdkfPipeline(CdkfPipeline&&) = default;
CdkfPipeline& CdkfPipeline::operator=(CdkfPipeline&&) = default;

// Algorithm 1 of the paper, one frame.
std::vector<TrackOutput> CdkfPipeline::Step(const std::vector<AgentFrame>& frame) {
  ProjectToEgoInto(frame, &ws_->boxes);  // every agent's boxes in the ego frame
  if (params_.error_model) AssignErrors(*params_.error_model, frame, &ws_->boxes);
  if (params_.latency.compensation) CompensateLatency(frame);
  Record(&projected_);
  if (params_.cascade) return StepCascade(frame.size());
  if (params_.graph_fusion) {
    // The graph over the centroids: cross-agent CIoU + Hungarian groups as anchors, then the
    // graph-Laplacian refinement of every position.
    MatchAcrossAgentsInto(params_.cross_agent_ciou_threshold, params_.cross_agent_gating,
                          params_.consistency_gate, ws_.get());
    RefineWithLaplacianInto(params_.laplacian, params_.anchor_weighting, ws_.get());
  }
  Record(&refined_);
  measurements_.clear();
  if (params_.clustering) {  // DBSCAN clusters, one representative each
    SelectRepresentativesInto(ws_->boxes, params_, ws_.get(), &measurements_);
  } else {
    for (const FrameBox& b : ws_->boxes) measurements_.push_back(b.det);
  }
  // Associate, update, birth, predict the unmatched, wavelet-smooth (Ab3dmotTracker::Step).
  std::vector<TrackOutput> out = tracker_.Step(measurements_);
  ApplyTrackConfidence(params_.confidence, &out, &ws_->confirmed);  // the output policy
  return out;
}

void CdkfPipeline::CompensateLatency(const std::vector<AgentFrame>& frame) {
  if (params_.latency.track_motion) tracker_.Kinematics(&ws_->kinematics);
  compensator_.BeginFrame(ws_->kinematics);
  std::vector<FrameBox>& boxes = ws_->boxes;
  const double max_age = params_.latency.max_age;
  if (max_age > 0) {
    std::erase_if(boxes, [&](const FrameBox& b) { return frame[b.agent].age > max_age; });
  }
  std::vector<Detection*>& of_agent = ws_->late;
  for (size_t a = 0; a < frame.size(); ++a) {
    if (frame[a].age <= 0) continue;
    of_agent.clear();
    for (FrameBox& b : boxes)
      if (b.agent == static_cast<int>(a)) of_agent.push_back(&b.det);
    compensator_.Compensate(static_cast<int>(a), frame[a].age, of_agent);
  }
}

std::vector<TrackOutput> CdkfPipeline::StepCascade(size_t num_agents) {
  Record(&refined_);  // nothing is refined
  std::vector<std::vector<Detection>>& per_agent = ws_->per_agent;
  per_agent.resize(num_agents);
  for (auto& a : per_agent) a.clear();
  measurements_.clear();
  for (const FrameBox& b : ws_->boxes) {
    per_agent[b.agent].push_back(b.det);
    measurements_.push_back(b.det);
  }
  std::vector<TrackOutput> out = tracker_.StepSequential(per_agent);
  ApplyTrackConfidence(params_.confidence, &out, &ws_->confirmed);
  return out;
}

void CdkfPipeline::Record(std::vector<Detection>* stage) const {
  if (!record_stages_) return;
  stage->clear();
  for (const FrameBox& b : ws_->boxes) stage->push_back(b.det);
}

PerClassPipeline::PerClassPipeline(const CdkfParams& params, int first_id)
    : params_(params), next_id_(first_id) {}

CdkfPipeline& PerClassPipeline::PipelineOf(int type, const std::vector<AgentFrame>& frame) {
  auto it = by_class_.find(type);
  if (it != by_class_.end()) return it->second;
  it = by_class_.emplace(type, CdkfPipeline(params_, next_id_)).first;
  CdkfPipeline& p = it->second;
  // The frames before this class's first detection, empty: a tracker of this class from the
  // sequence's start would have stepped over them (no track is born, none is reported).
  std::vector<AgentFrame> empty(frame.size());
  for (size_t a = 0; a < frame.size(); ++a) {
    empty[a].ego_T_agent = frame[a].ego_T_agent;
    empty[a].age = frame[a].age;
  }
  for (int f = 0; f < frames_; ++f) p.Step(empty);
  return p;
}

std::vector<TrackOutput> PerClassPipeline::Step(const std::vector<AgentFrame>& frame) {
  // The classes of this frame's detections (a new one gets its pipeline).
  bool several = by_class_.size() > 1;
  int only = by_class_.empty() ? -1 : by_class_.begin()->first;
  for (const AgentFrame& a : frame) {
    for (const Detection& d : a.detections) {
      if (only == -1) only = d.type;
      if (d.type != only) several = true;
      if (by_class_.find(d.type) == by_class_.end()) PipelineOf(d.type, frame);
    }
  }
  measurements_.clear();
  projected_.clear();
  refined_.clear();
  auto record = [&](const CdkfPipeline& p) {
    if (!record_stages_) return;
    measurements_.insert(measurements_.end(), p.last_measurements().begin(),
                         p.last_measurements().end());
    projected_.insert(projected_.end(), p.last_projected().begin(), p.last_projected().end());
    refined_.insert(refined_.end(), p.last_refined().begin(), p.last_refined().end());
  };
  std::vector<TrackOutput> out;
  ++frames_;
  if (by_class_.empty()) return out;  // nothing seen yet: no class to step
  if (!several) {                     // one class: the frame as it is, without copies
    CdkfPipeline& p = by_class_.begin()->second;
    p.RecordStages(record_stages_);
    p.set_next_id(next_id_);
    out = p.Step(frame);
    next_id_ = p.next_id();
    record(p);
    return out;
  }
  split_.resize(frame.size());
  for (auto& [type, p] : by_class_) {
    for (size_t a = 0; a < frame.size(); ++a) {
      split_[a].ego_T_agent = frame[a].ego_T_agent;
      split_[a].age = frame[a].age;
      split_[a].detections.clear();
      for (const Detection& d : frame[a].detections)
        if (d.type == type) split_[a].detections.push_back(d);
    }
    p.RecordStages(record_stages_);
    p.set_next_id(next_id_);
    std::vector<TrackOutput> tracks = p.Step(split_);
    next_id_ = p.next_id();
    out.insert(out.end(), std::make_move_iterator(tracks.begin()),
               std::make_move_iterator(tracks.end()));
    record(p);
  }
  return out;
}

std::vector<std::vector<TrackOutput>> TrackSequence(const CdkfParams& params,
                                                    const AgentFrames& per_agent, int* next_id,
                                                    const StepObserver& observe) {
  return TrackSequence(params, per_agent, AgentAges{}, next_id, observe);
}

std::vector<std::vector<TrackOutput>> TrackSequence(const CdkfParams& params,
                                                    const AgentFrames& per_agent,
                                                    const AgentAges& ages, int* next_id,
                                                    const StepObserver& observe) {
  const size_t num_frames = per_agent.empty() ? 0 : per_agent[0].size();
  for (const auto& agent : per_agent) CDKF_CHECK(agent.size() == num_frames);
  CDKF_CHECK(ages.size() <= per_agent.size());
  for (const auto& agent : ages) CDKF_CHECK(agent.empty() || agent.size() == num_frames);
  PerClassPipeline pipeline(params, *next_id);
  pipeline.RecordStages(observe != nullptr);
  std::vector<std::vector<TrackOutput>> out(num_frames);
  std::vector<AgentFrame> frame(per_agent.size());
  for (size_t f = 0; f < num_frames; ++f) {
    for (size_t a = 0; a < per_agent.size(); ++a) {
      frame[a].detections = per_agent[a][f];
      frame[a].age = a < ages.size() && !ages[a].empty() ? ages[a][f] : 0.0;
    }
    out[f] = pipeline.Step(frame);
    if (observe) observe(f, pipeline);
  }
  *next_id = pipeline.next_id();
  return out;
}

}  // namespace cdkf::tracker
