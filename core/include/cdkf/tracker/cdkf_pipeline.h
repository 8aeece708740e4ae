// CdkfPipeline: one frame of CDKF-Track (paper Algorithm 1) for any number of agents.
//
//   Step(frame):
//     1. ProjectToEgo        every agent's boxes into the ego frame (ego_T_agent); with an error
//                            model, each box's expected error (AssignErrors: agent, range from
//                            its own sensor, score, size); with latency compensation, a late
//                            agent's boxes moved to the frame's time (CompensateLatency)
//     2. MatchAcrossAgents   3D CIoU + Hungarian for every pair of agents; groups of matches
//                            (optionally gated spatially and solved per connected component; with
//                            a consistency gate, a match whose centres disagree beyond their
//                            errors is no group and its less precise box is "disputed")
//     3. RefineWithLaplacian fully connected graph over all centroids, anchors at each group's
//                            confidence-weighted mean (Section II-B), or at its inverse-variance
//                            mean or best-localized box
//     4. SelectRepresentatives DBSCAN on the refined centroids (clusters split where the gate
//                            says two objects); per cluster the most confident box (the paper),
//                            the best-localized box or the fused box, with the cluster's highest
//                            score boosted to 1 - (1 - cs)^2 when it holds several detections
//                            and the number of agents whose boxes it holds (Detection::agents)
//     5. tracker step        predict, associate (CIoU or GIoU + Hungarian), update, birth,
//                            wavelet-smooth, snapshot, age out (Ab3dmotTracker::Step)
//     6. track confidence    with a confidence model, each output's score is the probability
//                            that it is a true object and the improbable ones are not output
//                            (tracker/track_confidence.h; off by default)
//   With params.cascade stages 2-4 are replaced by track-level fusion: every agent's boxes update
//   the tracks in turn (Ab3dmotTracker::StepSequential, DMSTrack's design).
//
// Each stage can be switched off, which gives the paper's ablation rows; with every stage off
// and AB3DMOT's affinity the pipeline is the aggregated AB3DMOT baseline, output for output.
//
// Contract: call Step once per frame, frames in order, including frames without detections;
// the agent order of a frame is fixed over a sequence (agent 0 is the ego). One pipeline per
// sequence (ids continue through first_id); not thread-safe.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/assoc/sparse_assignment.h"
#include "cdkf/cluster/dbscan.h"
#include "cdkf/fusion/error_model.h"
#include "cdkf/fusion/graph_laplacian.h"
#include "cdkf/geometry/iou.h"
#include "cdkf/tracker/ab3dmot.h"
#include "cdkf/tracker/latency_compensation.h"
#include "cdkf/tracker/track_confidence.h"

namespace cdkf::tracker {

// A planar rigid transform in the Box3D axes: the ground plane is (x, z) and yaw turns x toward
// z, as a box's own yaw does. Maps agent coordinates into the ego frame:
// x' = cos(yaw) x - sin(yaw) z + tx, z' = sin(yaw) x + cos(yaw) z + tz, yaw' = yaw + box yaw.
struct PlanarTransform {
  double tx = 0, tz = 0;  // [m]
  double yaw = 0;         // [rad]
  Box3D Apply(const Box3D& b) const;
};

struct AgentFrame {
  std::vector<Detection> detections;
  PlanarTransform ego_T_agent;  // identity for boxes already in the ego frame
  // [s] how long before the frame's time these boxes were captured (0: in time). A late agent's
  // boxes are where the objects were then, and ego_T_agent the transform of that time.
  double age = 0;
};

// Where the anchors of a cross-agent group lie.
enum class AnchorWeighting {
  kScore,            // the paper: the confidence-weighted mean of the group's centres
  kInverseVariance,  // per axis, the mean weighted by 1 / sigma^2 of the error model
  kBestLocalized,    // the centre of the group's box with the smallest expected centre error
};

// Which box a cluster keeps (stage 4).
enum class RepresentativeRule {
  kHighestScore,   // the paper: the most confident box
  kBestLocalized,  // the box with the smallest expected centre error (sigma_x^2 + sigma_y^2 +
                   // sigma_z^2 of the error model)
  kFused,          // the best-localized box's size and yaw at the inverse-variance-weighted
                   // mean of the members' centres, with the fused (smaller) centre sigma
};

struct CdkfParams {
  // The localization error model of the detections (fusion/error_model.h). When set, every box
  // gets its sigma after projection (Detection::sigma, from the detecting agent, its range from
  // that agent's sensor, its score and size); the rules below that weigh boxes by it, and the
  // tracker's per-detection noise, need it.
  std::shared_ptr<const DetectionErrorModel> error_model;
  std::string error_model_source;  // "builtin" or a path, for reports
  // Stage 2-3: cross-agent matching and graph-Laplacian refinement.
  bool graph_fusion = true;
  double cross_agent_ciou_threshold = 0.0;  // a cross-agent pair with CIoU >= this is one object
  // Score only pairs that can pass the threshold (a spatial grid) and solve the matching per
  // connected component (assoc/sparse_assignment.h) instead of one dense Hungarian per agent pair.
  bool cross_agent_gating = false;
  LaplacianParams laplacian;
  AnchorWeighting anchor_weighting = AnchorWeighting::kScore;
  // Consistency gate (needs the error model; 0 = off): two boxes are taken to be one object only
  // when the squared Mahalanobis distance of their centres, sum over x, y, z of
  // d_k^2 / (sigma_a,k^2 + sigma_b,k^2), is at most this (a chi-square quantile with 3 degrees of
  // freedom: 11.34 keeps 99 % of true pairs). A cross-agent match beyond it is not a group, and
  // the members of a DBSCAN cluster are split into groups that agree (each around its
  // best-localized box), each keeping a representative, so that two objects are not merged into
  // one box.
  double consistency_gate = 0;
  // The score of a representative made only of disputed boxes (see FrameBox::disputed) is
  // multiplied by this, so that a box kept apart enters the tracks' score order after the boxes
  // that nothing disputes (1 = no change).
  double disputed_score_factor = 1.0;
  // Stage 4: DBSCAN redundancy reduction.
  bool clustering = true;
  double dbscan_eps = 1.0;  // [m] neighbourhood radius on the refined (x, y, z)
  int dbscan_min_points = 1;
  RepresentativeRule representative = RepresentativeRule::kHighestScore;
  // The score of a cluster's representative is its members' highest score (whichever box is
  // kept), boosted to 1 - (1 - cs)^2 when the cluster holds more than one detection.
  bool confidence_boost = true;
  // Track-level fusion instead of stages 2-4 (DMSTrack's cascade): the agents' boxes are not
  // fused, but update the tracks one agent after the other (Ab3dmotTracker::StepSequential).
  // REQUIRES: the constant-velocity motion model.
  bool cascade = false;
  // Before stage 2: late agents' boxes brought to the frame's time (AgentFrame::age;
  // tracker/latency_compensation.h); boxes older than latency.max_age are dropped. Off: every
  // box is fused as if it were captured now.
  LatencyParams latency;
  // Stage 5: tracking (affinity, thresholds, filter noise, wavelet refinement).
  Ab3dmotParams tracker;
  // Stage 6: the output policy (no model: every snapshot track with its measurement's score).
  TrackConfidenceParams confidence;
};

// One box of a frame after projection, remembering where it came from.
struct FrameBox {
  Detection det;
  int agent = 0;
  int index = 0;  // index in that agent's list
  // The consistency gate kept this box apart from a more precise box that it was matched or
  // clustered with: possibly the same object seen worse, possibly another object.
  bool disputed = false;
};

// The stages, exposed for tests.
std::vector<FrameBox> ProjectToEgo(const std::vector<AgentFrame>& frame);
// Groups of boxes (indices into `boxes`) taken to be one object by cross-agent matching; every
// box is in exactly one group (singletons for unmatched boxes), in order of their first box.
std::vector<std::vector<int>> MatchAcrossAgents(const std::vector<FrameBox>& boxes,
                                                double ciou_threshold, bool gating = false,
                                                double consistency_gate = 0);
void RefineWithLaplacian(const std::vector<std::vector<int>>& groups, const LaplacianParams& params,
                         std::vector<FrameBox>* boxes,
                         AnchorWeighting weighting = AnchorWeighting::kScore);
std::vector<Detection> SelectRepresentatives(const std::vector<FrameBox>& boxes, double eps,
                                             int min_points, bool boost);
// The same with the localization-aware rules (consistency gate, representative rule).
std::vector<Detection> SelectRepresentatives(const std::vector<FrameBox>& boxes,
                                             const CdkfParams& params);
// Sets every box's sigma from the model; the range is the centre's ground-plane distance from
// the detecting agent's sensor (the box before projection, in the agent's frame).
void AssignErrors(const DetectionErrorModel& model, const std::vector<AgentFrame>& frame,
                  std::vector<FrameBox>* boxes);
// The squared Mahalanobis distance of two boxes' centres under their summed sigmas.
double CentreMahalanobis2(const Detection& a, const Detection& b);

// Scratch buffers of the stages and the current frame's intermediate results (boxes, groups),
// kept by a CdkfPipeline so that a frame reuses the last frame's buffers; holds nothing that
// carries over to the next frame. Defined in cdkf_pipeline.cpp.
struct PipelineWorkspace;

class CdkfPipeline {
 public:
  CdkfPipeline(const CdkfParams& params, int first_id = 1);
  ~CdkfPipeline();
  CdkfPipeline(CdkfPipeline&&);
  CdkfPipeline& operator=(CdkfPipeline&&);

  std::vector<TrackOutput> Step(const std::vector<AgentFrame>& frame);

  // The tracker's input of the last Step (after fusion and clustering), for diagnostics.
  const std::vector<Detection>& last_measurements() const { return measurements_; }
  // With RecordStages(true), each Step also keeps the frame's boxes after projection to the ego
  // frame and after the graph-Laplacian refinement (all agents, in agent order), so that a
  // researcher can score each stage (cdkf track --dump-stages). Off by default (no copies).
  void RecordStages(bool on) { record_stages_ = on; }
  const std::vector<Detection>& last_projected() const { return projected_; }
  const std::vector<Detection>& last_refined() const { return refined_; }
  int next_id() const { return tracker_.next_id(); }
  void set_next_id(int id) { tracker_.set_next_id(id); }

 private:
  // Track-level fusion (params.cascade): the frame's boxes per agent into StepSequential.
  std::vector<TrackOutput> StepCascade(size_t num_agents);
  // Drops the boxes older than params.latency.max_age and moves the late agents' boxes to the
  // frame's time (LatencyCompensator).
  void CompensateLatency(const std::vector<AgentFrame>& frame);
  // Copies the frame's boxes into a stage's record when RecordStages is on.
  void Record(std::vector<Detection>* stage) const;

  CdkfParams params_;
  Ab3dmotTracker tracker_;
  std::vector<Detection> measurements_;
  bool record_stages_ = false;
  std::vector<Detection> projected_, refined_;
  std::unique_ptr<PipelineWorkspace> ws_;  // never null but in a moved-from pipeline
  LatencyCompensator compensator_;
};

// Tracks each object class (Detection::type) apart, as AB3DMOT runs one tracker per class: a
// frame's detections are split by class, keeping their order, and each class's CdkfPipeline
// steps on its own, so a box is never matched, fused or clustered with another class's boxes and
// a track keeps its class. Every class seen steps on every frame (empty when it has no
// detection). Ids come from one counter that each class's pipeline takes over in turn (class ids
// ascending), so they are unique across classes, and a frame's tracks are listed class by class.
// A pipeline made when its class first appears first steps over the frames before it, empty, so
// that its frame count (min_hits' warm-up) is the sequence's, as a tracker run on the whole
// sequence for that class would have it. With a single class this is exactly one CdkfPipeline.
class PerClassPipeline {
 public:
  explicit PerClassPipeline(const CdkfParams& params, int first_id = 1);

  std::vector<TrackOutput> Step(const std::vector<AgentFrame>& frame);
  int next_id() const { return next_id_; }

  // As CdkfPipeline's, over all classes (class by class) for the last Step.
  void RecordStages(bool on) { record_stages_ = on; }
  const std::vector<Detection>& last_measurements() const { return measurements_; }
  const std::vector<Detection>& last_projected() const { return projected_; }
  const std::vector<Detection>& last_refined() const { return refined_; }

 private:
  CdkfPipeline& PipelineOf(int type, const std::vector<AgentFrame>& frame);

  CdkfParams params_;
  int next_id_;
  int frames_ = 0;  // frames stepped so far
  bool record_stages_ = false;
  std::map<int, CdkfPipeline> by_class_;
  std::vector<AgentFrame> split_;  // scratch: one class's detections of the frame
  std::vector<Detection> measurements_, projected_, refined_;
};

// Called after each frame's step with the frame's index and the pipeline (its stages recorded).
using StepObserver = std::function<void(size_t frame, const PerClassPipeline& pipeline)>;

// Tracks one sequence (per_agent[a][f] as in TrackAggregated, identity transforms) class by
// class (PerClassPipeline) and advances *next_id. With an observer, the pipeline records its
// stages and the observer sees each frame.
std::vector<std::vector<TrackOutput>> TrackSequence(const CdkfParams& params,
                                                    const AgentFrames& per_agent, int* next_id,
                                                    const StepObserver& observe = nullptr);

// The age of each agent's boxes in each frame, ages[a][f] [s] (AgentFrame::age); an agent
// without a row, or a sequence without any, is in time.
using AgentAges = std::vector<std::vector<double>>;

// The same for late agents: frame f's boxes of agent a were captured ages[a][f] before it.
// REQUIRES: every row of ages has the sequence's number of frames.
std::vector<std::vector<TrackOutput>> TrackSequence(const CdkfParams& params,
                                                    const AgentFrames& per_agent,
                                                    const AgentAges& ages, int* next_id,
                                                    const StepObserver& observe = nullptr);

}  // namespace cdkf::tracker
