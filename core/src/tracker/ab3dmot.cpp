#include "cdkf/tracker/ab3dmot.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/assoc/sparse_assignment.h"
#include "cdkf/check.h"
#include "cdkf/geometry/ciou.h"
#include "cdkf/geometry/iou.h"
#include "cdkf/smoothing/haar_wavelet.h"

namespace cdkf::tracker {

namespace {

Box3D StateToBox(const Ab3dmotTracker::StateVec& x) {
  using T = Ab3dmotTracker;
  return Box3D{x[T::kX], x[T::kY], x[T::kZ], x[T::kL], x[T::kW], x[T::kH], x[T::kYaw]};
}

}  // namespace

Ab3dmotParams Ab3dmotPreset() { return Ab3dmotParams{}; }

AssociationResult AssociateGiou(const std::vector<Box3D>& detections,
                                const std::vector<Box3D>& tracks, double threshold) {
  return Associate(detections, tracks, Affinity::kGiou3d, threshold);
}

AssociationResult Associate(const std::vector<Box3D>& detections, const std::vector<Box3D>& tracks,
                            Affinity metric, double threshold) {
  AssociationResult out;
  const int nd = static_cast<int>(detections.size());
  const int nt = static_cast<int>(tracks.size());
  if (nt == 0 || nd == 0) {
    for (int d = 0; d < nd; ++d) out.unmatched_detections.push_back(d);
    for (int t = 0; t < nt; ++t) out.unmatched_tracks.push_back(t);
    return out;
  }
  // AB3DMOT stores the affinity in a float32 matrix; the rounding decides ties and gating.
  Eigen::MatrixXd neg_affinity(nd, nt);
  Eigen::MatrixXd affinity(nd, nt);
  // Each box's footprint, volume and radius once for all its pairs (the same values).
  const std::vector<PreparedBox> pd(detections.begin(), detections.end());
  const std::vector<PreparedBox> pt(tracks.begin(), tracks.end());
  for (int d = 0; d < nd; ++d)
    for (int t = 0; t < nt; ++t) {
      const double value =
          metric == Affinity::kGiou3d ? Giou3d(pd[d], pt[t]) : Ciou3d(pd[d], pt[t]);
      const float a = static_cast<float>(value);
      affinity(d, t) = static_cast<double>(a);
      neg_affinity(d, t) = -static_cast<double>(a);
    }
  const std::vector<Assignment> assigned = LinearSumAssignment(neg_affinity);
  std::vector<char> det_assigned(nd, 0), trk_assigned(nt, 0);
  for (const Assignment& a : assigned) {
    det_assigned[a.row] = 1;
    trk_assigned[a.col] = 1;
  }
  for (int d = 0; d < nd; ++d)
    if (!det_assigned[d]) out.unmatched_detections.push_back(d);
  for (int t = 0; t < nt; ++t)
    if (!trk_assigned[t]) out.unmatched_tracks.push_back(t);
  for (const Assignment& a : assigned) {
    if (affinity(a.row, a.col) < threshold) {
      out.unmatched_detections.push_back(a.row);
      out.unmatched_tracks.push_back(a.col);
    } else {
      out.matches.push_back({a.row, a.col});
    }
  }
  return out;
}

namespace {

// A pair outside the gate stands for what it is in the dense matrix: two far-apart boxes,
// whose -CIoU tends to 1 (and which are never kept).
constexpr double kFarPairCost = 1.0;

// AssociateGated on prepared boxes, with the caller's buffers (*out's vectors are reused).
void AssociateGatedInto(const std::vector<PreparedBox>& detections,
                        const std::vector<PreparedBox>& tracks, double threshold,
                        std::vector<CandidatePair>* pairs, SparseAssignmentWorkspace* ws,
                        std::vector<Assignment>* assigned, std::vector<char>* det_matched,
                        std::vector<char>* trk_matched, AssociationResult* out) {
  out->matches.clear();
  out->unmatched_detections.clear();
  out->unmatched_tracks.clear();
  const int nd = static_cast<int>(detections.size());
  const int nt = static_cast<int>(tracks.size());
  CiouCandidates(detections, tracks, threshold, true, pairs);
  det_matched->assign(static_cast<size_t>(nd), 0);
  trk_matched->assign(static_cast<size_t>(nt), 0);
  SparseAssignment(nd, nt, *pairs, kFarPairCost, ws, assigned);
  for (const Assignment& a : *assigned) {
    out->matches.push_back({a.row, a.col});
    (*det_matched)[a.row] = 1;
    (*trk_matched)[a.col] = 1;
  }
  for (int d = 0; d < nd; ++d)
    if (!(*det_matched)[d]) out->unmatched_detections.push_back(d);
  for (int t = 0; t < nt; ++t)
    if (!(*trk_matched)[t]) out->unmatched_tracks.push_back(t);
}

}  // namespace

AssociationResult AssociateGated(const std::vector<Box3D>& detections,
                                 const std::vector<Box3D>& tracks, double threshold) {
  const std::vector<PreparedBox> pd(detections.begin(), detections.end());
  const std::vector<PreparedBox> pt(tracks.begin(), tracks.end());
  std::vector<CandidatePair> pairs;
  SparseAssignmentWorkspace ws;
  std::vector<Assignment> assigned;
  std::vector<char> det_matched, trk_matched;
  AssociationResult out;
  AssociateGatedInto(pd, pt, threshold, &pairs, &ws, &assigned, &det_matched, &trk_matched, &out);
  return out;
}

void KalmanPredictConstantVelocity(const KalmanCovariance& q, KalmanState* x, KalmanCovariance* p) {
  // F adds state k + 7 (a velocity) to state k (its position) for k < 3.
  x->head<3>() += x->tail<3>();
  p->topRows<3>() += p->bottomRows<3>();  // F P
  p->leftCols<3>() += p->rightCols<3>();  // (F P) F^T
  *p += q;
}

void KalmanUpdateBox(const KalmanMeasurement& z, double r, KalmanState* x, KalmanCovariance* p) {
  KalmanUpdateBox(z, KalmanMeasurement::Constant(r), x, p);
}

void KalmanUpdateBox(const KalmanMeasurement& z, const KalmanMeasurement& r, KalmanState* x,
                     KalmanCovariance* p) {
  constexpr int kM = 7;
  // P H^T is the first 7 columns of P, S = H P H^T + R its top-left block plus R's diagonal.
  const Eigen::Matrix<double, 10, kM> pht = p->leftCols<kM>();
  Eigen::Matrix<double, kM, kM> s = p->topLeftCorner<kM, kM>();
  s.diagonal() += r;
  // K = P H^T S^-1: K^T = S^-1 (P H^T)^T since S is symmetric, solved with S = L L^T. S is
  // positive definite (a covariance block plus r > 0 on the diagonal), so Cholesky needs no
  // pivoting. Written out for 7 x 7: Eigen's LDLT and its triangular solve with ten right-hand
  // sides went through dynamic-size block products and took half of the update.
  Eigen::Matrix<double, kM, 10> kt = pht.transpose();
  Eigen::Matrix<double, kM, kM> l = Eigen::Matrix<double, kM, kM>::Zero();
  bool positive = true;
  for (int j = 0; j < kM; ++j) {
    double d = s(j, j);
    for (int m = 0; m < j; ++m) d -= l(j, m) * l(j, m);
    if (!(d > 0)) {
      positive = false;
      break;
    }
    l(j, j) = std::sqrt(d);
    for (int i = j + 1; i < kM; ++i) {
      double v = s(i, j);
      for (int m = 0; m < j; ++m) v -= l(i, m) * l(j, m);
      l(i, j) = v / l(j, j);
    }
  }
  if (positive) {
    for (int i = 0; i < kM; ++i) {  // L Y = B, row by row
      for (int m = 0; m < i; ++m) kt.row(i) -= l(i, m) * kt.row(m);
      kt.row(i) /= l(i, i);
    }
    for (int i = kM - 1; i >= 0; --i) {  // L^T X = Y
      for (int m = i + 1; m < kM; ++m) kt.row(i) -= l(m, i) * kt.row(m);
      kt.row(i) /= l(i, i);
    }
  } else {  // not reached with r > 0; LDLT copes with a semi-definite S
    kt = s.ldlt().solve(pht.transpose());
  }
  const Eigen::Matrix<double, 10, kM> k = kt.transpose();
  const KalmanMeasurement y = z - x->head<kM>();
  *x += k * y;
  // Joseph form: (I - K H) P = P - K (H P) = P - K P_top =: A; then A (I - K H)^T + K R K^T
  // = A - A_left K^T + K R K^T = A - (A_left - K R) K^T, one product fewer (K R scales K's
  // columns by R's diagonal).
  KalmanCovariance a = *p;
  a.noalias() -= k.lazyProduct(p->topRows<kM>());
  const Eigen::Matrix<double, 10, kM> b = a.leftCols<kM>() - k * r.asDiagonal();
  KalmanCovariance joseph = a;
  joseph.noalias() -= b.lazyProduct(k.transpose());
  *p = 0.5 * (joseph + joseph.transpose());
}

Ab3dmotTracker::Ab3dmotTracker(const Ab3dmotParams& params, int first_id)
    : params_(params), next_id_(first_id) {
  CDKF_CHECK(params_.motion != MotionModel::kLearned ||
             (params_.learned && params_.learned->ShapesValid()));
  motion_ = MakeTrackMotion(params_);
}

std::vector<TrackOutput> Ab3dmotTracker::Step(const std::vector<Detection>& detections) {
  frame_count_ += 1;
  Predict();
  Associate(detections);
  Update(detections);
  Birth(detections);
  Smooth();
  std::vector<TrackOutput> out = Snapshot();
  AgeOut();
  return out;
}

std::vector<TrackOutput> Ab3dmotTracker::StepSequential(
    const std::vector<std::vector<Detection>>& per_agent) {
  CDKF_CHECK(motion_->SequentialUpdates());
  frame_count_ += 1;
  Predict();
  for (const std::vector<Detection>& detections : per_agent) {
    Associate(detections);
    Update(detections);
    Birth(detections);
  }
  Smooth();
  std::vector<TrackOutput> out = Snapshot();
  AgeOut();
  return out;
}

void Ab3dmotTracker::Kinematics(std::vector<TrackKinematics>* out) const {
  out->clear();
  for (const Track& t : tracks_) {
    TrackKinematics k;
    k.position = t.motion.x.segment<3>(kX);
    if (params_.motion == MotionModel::kLearned) {
      k.velocity = filter::MeanVelocity(t.motion.learned).head<3>();
      k.has_velocity = t.motion.learned.updates >= 2;
    } else {
      k.velocity = t.motion.x.segment<3>(kVx);
      k.has_velocity = t.hits >= 2;
    }
    out->push_back(k);
  }
}

const std::vector<TrackMotionState*>& Ab3dmotTracker::MotionStates() {
  std::vector<TrackMotionState*>& states = scratch_.states;
  states.clear();
  for (Track& t : tracks_) states.push_back(&t.motion);
  return states;
}

void Ab3dmotTracker::Predict() {
  motion_->Predict(MotionStates());
  for (Track& t : tracks_) {
    t.time_since_update += 1;
    t.age += 1;
  }
}

void Ab3dmotTracker::Associate(const std::vector<Detection>& detections) {
  Scratch& s = scratch_;
  if (params_.gating && params_.affinity == Affinity::kCiou3d) {
    s.det_prepared.clear();
    s.trk_prepared.clear();
    for (const Detection& d : detections) s.det_prepared.emplace_back(d.box);
    for (const Track& t : tracks_) s.trk_prepared.emplace_back(StateToBox(t.motion.x));
    AssociateGatedInto(s.det_prepared, s.trk_prepared, params_.giou_threshold, &s.pairs, &s.sparse,
                       &s.assigned, &s.det_matched, &s.trk_matched, &s.assoc);
  } else {
    s.det_boxes.clear();
    s.trk_boxes.clear();
    for (const Detection& d : detections) s.det_boxes.push_back(d.box);
    for (const Track& t : tracks_) s.trk_boxes.push_back(StateToBox(t.motion.x));
    s.assoc =
        tracker::Associate(s.det_boxes, s.trk_boxes, params_.affinity, params_.giou_threshold);
  }
}

void Ab3dmotTracker::Update(const std::vector<Detection>& detections) {
  std::vector<const Detection*>& measurement = scratch_.measurement;
  measurement.assign(tracks_.size(), nullptr);
  for (const auto& [d, ti] : scratch_.assoc.matches) {
    Track& t = tracks_[ti];
    measurement[ti] = &detections[d];
    // A track that another agent's detection already updated in this frame (StepSequential) has
    // its hit for the frame.
    if (t.time_since_update > 0) t.hits += 1;
    t.time_since_update = 0;
    t.info = detections[d];
  }
  motion_->Correct(MotionStates(), measurement);
}

void Ab3dmotTracker::Birth(const std::vector<Detection>& detections) {
  for (int d : scratch_.assoc.unmatched_detections) {
    Track t;
    motion_->Start(detections[d], &t.motion);
    t.id = next_id_++;
    t.info = detections[d];
    if (params_.wavelet.enabled) t.history.reserve(static_cast<size_t>(params_.wavelet.window) + 1);
    tracks_.push_back(std::move(t));
  }
}

void Ab3dmotTracker::Smooth() {
  // Every live track's position enters its wavelet window each frame (oldest track first, so
  // the order of work does not depend on the output order).
  std::vector<Eigen::Vector3d>& position = scratch_.position;
  position.resize(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) position[i] = RefinedPosition(tracks_[i]);
}

// What a track reports is a box a result file can hold, whatever its filter did: false (not
// reported) for a state that is not finite, and sizes held to [kMinBoxSize, kMaxBoxSize]. Input
// within the bounds of Box3D::Make can still drive a size through zero (a learned gain, or
// sizes that jump between 1e-6 m and 1e3 m from one frame to the next); data of this world
// never comes near either end.
namespace {
bool OutputBox(Box3D* box) {
  if (!std::isfinite(box->x) || !std::isfinite(box->y) || !std::isfinite(box->z) ||
      !std::isfinite(box->l) || !std::isfinite(box->w) || !std::isfinite(box->h) ||
      !std::isfinite(box->yaw)) {
    return false;
  }
  box->l = std::clamp(box->l, kMinBoxSize, kMaxBoxSize);
  box->w = std::clamp(box->w, kMinBoxSize, kMaxBoxSize);
  box->h = std::clamp(box->h, kMinBoxSize, kMaxBoxSize);
  return true;
}
}  // namespace

std::vector<TrackOutput> Ab3dmotTracker::Snapshot() const {
  std::vector<TrackOutput> out;
  out.reserve(tracks_.size());
  const std::vector<Eigen::Vector3d>& position = scratch_.position;
  // Newest track first, as AB3DMOT iterates reversed(self.trackers).
  for (int i = static_cast<int>(tracks_.size()) - 1; i >= 0; --i) {
    const Track& t = tracks_[i];
    if (t.time_since_update < params_.max_age &&
        (t.hits >= params_.min_hits || frame_count_ <= params_.min_hits)) {
      Box3D box = StateToBox(t.motion.x);
      box.x = position[i][0];
      box.y = position[i][1];
      box.z = position[i][2];
      if (OutputBox(&box)) out.push_back({t.id, box, t.info, t.hits, t.time_since_update, t.age});
    }
  }
  return out;
}

void Ab3dmotTracker::AgeOut() {
  // The tracks that aged out go, the others keep their order (one pass instead of an erase per
  // deleted track, each of which moved every younger track).
  size_t kept = 0;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (tracks_[i].time_since_update >= params_.max_age) continue;
    if (kept != i) tracks_[kept] = std::move(tracks_[i]);
    ++kept;
  }
  tracks_.erase(tracks_.begin() + static_cast<std::ptrdiff_t>(kept), tracks_.end());
}

Eigen::Vector3d Ab3dmotTracker::RefinedPosition(Track& t) {
  const Eigen::Vector3d p(t.motion.x[kX], t.motion.x[kY], t.motion.x[kZ]);
  const WaveletParams& w = params_.wavelet;
  if (!w.enabled) return p;
  t.history.push_back(p);
  if (static_cast<int>(t.history.size()) > w.window) t.history.erase(t.history.begin());
  Eigen::Vector3d refined = p;
  const size_t n = t.history.size();
  // The three axes side by side (each with its own sums, in the same order as one axis alone).
  std::vector<double>& signal = scratch_.signal;  // axis a's window at [a n, (a + 1) n)
  signal.resize(3 * n);
  double slope[3] = {0, 0, 0}, intercept[3] = {0, 0, 0};
  if (w.detrend && n >= 2) {
    // Least-squares line through each axis' window (index i as time), removed before denoising.
    const double mean_i = (static_cast<double>(n) - 1) / 2;
    double mean_x[3] = {0, 0, 0};
    for (size_t i = 0; i < n; ++i)
      for (int axis = 0; axis < 3; ++axis) mean_x[axis] += t.history[i][axis];
    for (int axis = 0; axis < 3; ++axis) mean_x[axis] /= static_cast<double>(n);
    double sxx = 0, sxy[3] = {0, 0, 0};
    for (size_t i = 0; i < n; ++i) {
      const double di = static_cast<double>(i) - mean_i;
      sxx += di * di;
      for (int axis = 0; axis < 3; ++axis) sxy[axis] += di * (t.history[i][axis] - mean_x[axis]);
    }
    for (int axis = 0; axis < 3; ++axis) {
      slope[axis] = sxy[axis] / sxx;
      intercept[axis] = mean_x[axis] - slope[axis] * mean_i;
      for (size_t i = 0; i < n; ++i)
        signal[axis * n + i] =
            t.history[i][axis] - (intercept[axis] + slope[axis] * static_cast<double>(i));
    }
  } else {
    for (int axis = 0; axis < 3; ++axis)
      for (size_t i = 0; i < n; ++i) signal[axis * n + i] = t.history[i][axis];
  }
  for (int axis = 0; axis < 3; ++axis) {
    const double last_trend = intercept[axis] + slope[axis] * static_cast<double>(n - 1);
    refined[axis] =
        HaarDenoiseLast(std::span<const double>(signal.data() + axis * n, n), w.levels, w.alpha) +
        last_trend;
  }
  if (w.feedback) {
    t.motion.x[kX] = refined[0];
    t.motion.x[kY] = refined[1];
    t.motion.x[kZ] = refined[2];
    t.history.back() = refined;
  }
  return refined;
}

std::vector<Ab3dmotTracker::StateMat> Ab3dmotTracker::Covariances() const {
  std::vector<StateMat> out;
  for (const Track& t : tracks_) out.push_back(t.motion.p);
  return out;
}

std::vector<std::vector<TrackOutput>> TrackAggregated(const Ab3dmotParams& params,
                                                      const AgentFrames& per_agent, int* next_id) {
  const size_t num_frames = per_agent.empty() ? 0 : per_agent[0].size();
  for (const auto& agent : per_agent) CDKF_CHECK(agent.size() == num_frames);
  Ab3dmotTracker trk(params, *next_id);
  std::vector<std::vector<TrackOutput>> out(num_frames);
  std::vector<Detection> dets;
  for (size_t f = 0; f < num_frames; ++f) {
    dets.clear();
    for (const auto& agent : per_agent) dets.insert(dets.end(), agent[f].begin(), agent[f].end());
    out[f] = trk.Step(dets);
  }
  *next_id = trk.next_id();
  return out;
}

}  // namespace cdkf::tracker
