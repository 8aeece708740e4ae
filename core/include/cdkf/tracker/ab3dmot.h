// Ab3dmotTracker: AB3DMOT's 3D multi-object tracker (Weng et al.), as DMSTrack configures it for
// V2V4Real, re-implemented so that its outputs match the original's line for line; with the
// learned motion model and the wavelet it is also CDKF-Track's tracker (paper Section III-B).
//
// Per frame, Step is the tracking half of Algorithm 1, one named step a line:
//  1. Predict    every track's prior through its motion model (TrackMotion): AB3DMOT's 10-D
//                constant-velocity Kalman filter (x, y, z, yaw, l, w, h, vx, vy, vz; yaw wrapped to
//                [-pi, pi)) or the learned filter (Eqs. 1-2);
//  2. Associate  detections with predicted tracks: Hungarian (SciPy's solver) on the 3D GIoU or
//                CIoU affinity stored as float32, a pair kept when its affinity >= the threshold;
//  3. Update     matched tracks with their detection (the Kalman update with H selecting the box,
//                R = r I or the detection's own noise, Joseph-form covariance, orientation flipped
//                by pi when it differs from the detection by more than 90 deg; or Eq. 3);
//  4. Birth      a track for every unmatched detection, in the order AB3DMOT lists them
//                (detections the solver left unassigned by index, then rejected pairs by row);
//  5. Smooth     every track's position through its Haar-wavelet window (when enabled);
//  6. Snapshot   the tracks with time_since_update < max_age and (hits >= min_hits, or the frame
//                counter <= min_hits), newest track first;
//  7. AgeOut     delete the tracks with time_since_update >= max_age.
//
// Contract: call Step once per frame, including frames without detections, in frame order. One
// tracker per sequence (ids continue across sequences through `first_id`). Not thread-safe: one
// tracker per thread.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/assoc/sparse_assignment.h"
#include "cdkf/filter/learned_kf.h"
#include "cdkf/fusion/error_model.h"
#include "cdkf/geometry/box.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::tracker {

// One detection as AB3DMOT carries it: the box for tracking plus the fields it copies to its
// output unchanged (AB3DMOT's "info").
struct Detection {
  Box3D box;
  double score = 0;                       // detector confidence
  int type = 2;                           // KITTI class id (1 Pedestrian, 2 Car, 3 Cyclist)
  double alpha = 0;                       // [rad] observation angle
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;  // [px] 2D box
  // Expected localization error of the box (fusion/error_model.h), set by the pipeline when it
  // has an error model; all zero when unknown.
  ErrorSigma sigma = ErrorSigma::Zero();
  // How many agents' boxes this measurement fused (a cluster's distinct agents, set by the
  // pipeline's clustering); 1 for a single box.
  int agents = 1;
};

// One output line: the track id, its filtered box and the info of its last matched detection,
// with the track's bookkeeping at this frame (what tracker/track_confidence.h learns from).
struct TrackOutput {
  int id = 0;
  Box3D box;
  Detection info;
  int hits = 1;               // [frames] frames with a matched detection since birth
  int time_since_update = 0;  // [frames] consecutive frames without one (0: updated now)
  int age = 0;                // [frames] frames since birth
};

// AB3DMOT's constant-velocity Kalman filter (filterpy semantics) on the 10-D state
// [x y z yaw l w h vx vy vz]: F = I with the velocity added to the position, H = [I_7 0],
// R = r I. Written out for that structure instead of as dense 10 x 10 products: the products by F
// and H only copy and add entries, and Eigen's general product is slow at these sizes
// (benchmarks/README.md, "Core, evaluation and storage: measurements behind the design").
using KalmanState = Eigen::Matrix<double, 10, 1>;
using KalmanCovariance = Eigen::Matrix<double, 10, 10>;
using KalmanMeasurement = Eigen::Matrix<double, 7, 1>;

// x = F x, P = F P F^T + Q. The same values, bit for bit, as the dense products: every entry of
// F P and of (F P) F^T is one entry or the sum of two.
void KalmanPredictConstantVelocity(const KalmanCovariance& q, KalmanState* x, KalmanCovariance* p);

// The update with z: K = P H^T S^-1 with S = H P H^T + R, x += K (z - H x), and
// the Joseph form P = (I - K H) P (I - K H)^T + K R K^T, symmetrized. The Joseph form is
// evaluated as A = P - K P_top, P = A - (A_left - r K) K^T (P_top: the first 7 rows, A_left:
// the first 7 columns), the same matrix in fewer operations, so it agrees with the dense
// products to rounding (checked against them in ab3dmot_tracker_test.cpp). The gain comes from a
// Cholesky factorisation of S, which is positive definite for r > 0.
void KalmanUpdateBox(const KalmanMeasurement& z, double r, KalmanState* x, KalmanCovariance* p);
// The same with a diagonal R = diag(r_diag) (r_diag > 0): one detection's own noise. With every
// entry equal to r it computes the values of the scalar form bit for bit.
void KalmanUpdateBox(const KalmanMeasurement& z, const KalmanMeasurement& r_diag, KalmanState* x,
                     KalmanCovariance* p);

// The affinity of a detection-track pair used for association.
enum class Affinity {
  kGiou3d,  // AB3DMOT's 3D generalized IoU
  kCiou3d,  // 3D complete IoU (the CDKF-Track paper)
};

// Wavelet refinement of track positions (paper Section IV-B): the output position of a track is
// the last sample of the Haar-denoised window of its last `window` positions (per axis).
struct WaveletParams {
  bool enabled = false;
  int window = 16;        // W_w, positions kept per track
  int levels = 3;         // Haar decomposition depth (reduced for short windows)
  double alpha = 1.0;     // threshold scale in lambda = alpha sigma sqrt(2 log N)
  bool feedback = false;  // also write the refined position into the filter state
  // Denoise the residual of the window's least-squares line instead of the raw positions. Haar
  // shrinkage of a moving object's raw positions pulls the newest sample back toward the
  // window's block means (a lag of several frames times the velocity); removing the linear
  // trend first keeps the motion and attenuates only the fluctuations around it.
  bool detrend = true;
};

// The motion model of the tracks.
enum class MotionModel {
  kConstantVelocity,  // AB3DMOT's 10-D constant-velocity Kalman filter
  kLearned,           // the data-driven filter of core/filter/learned_kf.h (paper Eqs. 1-3)
};

struct Ab3dmotParams {
  MotionModel motion = MotionModel::kConstantVelocity;
  std::shared_ptr<const filter::LearnedKfWeights> learned;  // REQUIRED for kLearned
  std::string learned_source;  // where the weights came from ("builtin" or a path), for reports
  Affinity affinity = Affinity::kGiou3d;
  double giou_threshold = -0.2;  // minimum affinity of a kept match (GIoU or CIoU)
  // CIoU only: score just the pairs that can pass the threshold (a spatial grid) and match per
  // connected component (AssociateGated) instead of AB3DMOT's dense Hungarian.
  bool gating = false;
  int min_hits = 3;              // hits before a track is output (except in the first frames)
  int max_age = 2;               // frames without update before a track is deleted
  double p0_box = 10.0;          // initial covariance of the box states [m^2], [rad^2]
  double p0_velocity = 10000.0;  // initial covariance of the velocity states [m^2/frame^2]
  double q_box = 1.0;            // process noise of the box states
  double q_velocity = 0.01;      // process noise of the velocity states
  double r = 1.0;                // measurement noise (all 7 components)
  // Constant velocity only: R of each update from the detection's own error model sigma,
  // R = noise_scale * diag(sigma^2), instead of r I (DMSTrack's per-detection observation
  // covariance); a detection without sigma falls back to r I.
  bool per_detection_noise = false;
  double noise_scale = 1.0;
  WaveletParams wavelet;  // off for AB3DMOT
};

// The parameters of the named preset "ab3dmot" (DMSTrack's configs/v2v4real.yml).
Ab3dmotParams Ab3dmotPreset();

// The association step's result: matches (det, trk), unmatched detections in AB3DMOT's order,
// unmatched tracks.
struct AssociationResult {
  std::vector<std::pair<int, int>> matches;
  std::vector<int> unmatched_detections;
  std::vector<int> unmatched_tracks;
};

// What a motion model keeps of one track. x is AB3DMOT's 10-D state; its first seven entries are
// the track's box, which every model keeps current. p is the constant-velocity filter's
// covariance; learned the learned filter's history and gain state.
struct TrackMotionState {
  KalmanState x = KalmanState::Zero();
  KalmanCovariance p = KalmanCovariance::Identity();
  filter::LearnedTrackState learned;
};

// How the tracks move and take their measurements, behind one interface so that the tracker's
// step is the same for every model. Each call takes all tracks of a frame at once (the learned
// filter runs its networks batched).
class TrackMotion {
 public:
  virtual ~TrackMotion() = default;
  // The state of a new track from its first detection.
  virtual void Start(const Detection& first, TrackMotionState* state) = 0;
  // Replaces every track's state by its prior for the next frame.
  virtual void Predict(const std::vector<TrackMotionState*>& tracks) = 0;
  // Corrects track i with measurements[i]; nullptr: the track has no measurement this frame.
  virtual void Correct(const std::vector<TrackMotionState*>& tracks,
                       const std::vector<const Detection*>& measurements) = 0;
  // True when Correct may run more than once between two Predicts (one update per agent).
  virtual bool SequentialUpdates() const = 0;
};

// The motion model the parameters name (params.motion): ConstantVelocityMotion or the learned
// filter. REQUIRES: learned weights for MotionModel::kLearned.
std::unique_ptr<TrackMotion> MakeTrackMotion(const Ab3dmotParams& params);

// Where a live track was after the last frame and how it moves, in the tracker's frame.
struct TrackKinematics {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // [m] the filtered box centre
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // [m/frame]
  bool has_velocity = false;  // false: a track seen once, whose velocity is not known yet
};

class Ab3dmotTracker {
 public:
  // State index of the 10-D filter.
  enum StateIndex { kX = 0, kY, kZ, kYaw, kL, kW, kH, kVx, kVy, kVz, kStateDim };
  static constexpr int kMeasDim = 7;
  // The filter's types (KalmanPredictConstantVelocity / KalmanUpdateBox above).
  using StateVec = KalmanState;
  using StateMat = KalmanCovariance;
  using MeasVec = KalmanMeasurement;
  static_assert(static_cast<int>(StateVec::RowsAtCompileTime) == static_cast<int>(kStateDim) &&
                static_cast<int>(MeasVec::RowsAtCompileTime) == static_cast<int>(kMeasDim));

  explicit Ab3dmotTracker(const Ab3dmotParams& params, int first_id = 1);

  // Processes one frame's detections (in the order that sets Hungarian ties and birth order).
  std::vector<TrackOutput> Step(const std::vector<Detection>& detections);
  // Track-level cooperative fusion (DMSTrack's sequential updates): one prediction, then each
  // agent's detections in turn (per_agent[0] the ego) are associated with every track, the
  // tracks born from an earlier agent in this frame included, update the matched tracks (each
  // with its own measurement noise) and birth tracks from the rest. A track updated by several
  // agents counts one hit. REQUIRES: the constant-velocity motion model.
  std::vector<TrackOutput> StepSequential(const std::vector<std::vector<Detection>>& per_agent);

  // The id the next new track will get (AB3DMOT's ID_count).
  int next_id() const { return next_id_; }
  // Sets the id the next new track gets: several trackers that share one counter (one tracker
  // per class, PerClassPipeline) hand it on to each other.
  void set_next_id(int id) { next_id_ = id; }
  int num_tracks() const { return static_cast<int>(tracks_.size()); }
  // Every live track's position and velocity after the last Step, in creation order: the
  // constant-velocity filter's velocity states, or the learned filter's mean velocity over its
  // posteriors (the skip path of its prediction). Clears *out first.
  void Kinematics(std::vector<TrackKinematics>* out) const;
  // Covariance of each live track, in creation order (for tests and diagnostics).
  std::vector<StateMat> Covariances() const;

 private:
  struct Track {
    TrackMotionState motion;
    int id = 0;
    int hits = 1;
    int time_since_update = 0;
    int age = 0;  // [frames] since birth
    Detection info;
    std::vector<Eigen::Vector3d> history;  // last wavelet.window filtered positions, oldest first
  };

  // The steps of Step, in order (see the top of this file).
  void Predict();
  void Associate(const std::vector<Detection>& detections);  // into scratch_.assoc
  void Update(const std::vector<Detection>& detections);     // scratch_.assoc's matches
  void Birth(const std::vector<Detection>& detections);      // scratch_.assoc's unmatched
  void Smooth();                                             // into scratch_.position
  std::vector<TrackOutput> Snapshot() const;
  void AgeOut();

  // Appends the track's filtered position to its history and returns the position to output.
  Eigen::Vector3d RefinedPosition(Track& track);
  // Every track's motion state, in track order (the motion model's batch).
  const std::vector<TrackMotionState*>& MotionStates();

  Ab3dmotParams params_;
  std::unique_ptr<TrackMotion> motion_;
  std::vector<Track> tracks_;
  int next_id_;
  int frame_count_ = 0;

  // Per-frame scratch, kept so that a frame reuses the buffers of the last one (no state).
  struct Scratch {
    std::vector<Box3D> det_boxes, trk_boxes;
    std::vector<PreparedBox> det_prepared, trk_prepared;
    std::vector<CandidatePair> pairs;
    std::vector<Assignment> assigned;
    SparseAssignmentWorkspace sparse;
    std::vector<char> det_matched, trk_matched;
    AssociationResult assoc;
    std::vector<TrackMotionState*> states;
    std::vector<const Detection*> measurement;
    std::vector<Eigen::Vector3d> position;
    std::vector<double> signal;
  };
  Scratch scratch_;
};

// Detections of one sequence: per_agent[a][f] holds agent a's detections of frame f.
using AgentFrames = std::vector<std::vector<std::vector<Detection>>>;

// Tracks one sequence with a fresh tracker whose ids start at *next_id, feeding each frame the
// agents' boxes aggregated in agent order (ego first), each agent's in its own order — the
// "V2V4Real MA MOT" baseline; with one agent, single-agent tracking. Returns the outputs of every
// frame and advances *next_id past the ids used (AB3DMOT carries the counter across sequences).
// REQUIRES: every agent has the same number of frames.
std::vector<std::vector<TrackOutput>> TrackAggregated(const Ab3dmotParams& params,
                                                      const AgentFrames& per_agent, int* next_id);

// The association step alone, exposed for tests (AssociationResult above). Affinity is GIoU3D
// rounded to float32.
AssociationResult AssociateGiou(const std::vector<Box3D>& detections,
                                const std::vector<Box3D>& tracks, double threshold);
// The same with a chosen affinity.
AssociationResult Associate(const std::vector<Box3D>& detections, const std::vector<Box3D>& tracks,
                            Affinity affinity, double threshold);
// CIoU association over the spatially gated pairs (assoc/sparse_assignment.h): the matches are
// a maximum-cardinality, minimum-cost matching of the pairs with float32 CIoU >= threshold;
// unmatched detections and tracks in increasing index order.
AssociationResult AssociateGated(const std::vector<Box3D>& detections,
                                 const std::vector<Box3D>& tracks, double threshold);

}  // namespace cdkf::tracker
