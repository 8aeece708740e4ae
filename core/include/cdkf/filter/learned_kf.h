// LearnedKf: the data-driven Kalman filter of the paper (Section II-A, Eqs. 1-3, after
// HybridTrack), sized for speed.
//
// State (7-D, Box3D order): s = (x, y, z, yaw, l, w, h).
//   Eq. (1)  dx     = f_theta(x_post(t-1), H(t-1))        residual predictor (an MLP)
//   Eq. (2)  x_prior = x_post(t-1) + beta * dx
//   Eq. (3)  x_post  = x_prior + G (z - x_prior)           G = diag(g), g in (0, 1)^7 from a GRU
//
// f_theta(x_post, H) = v(H) + MLP(features): v(H) is the mean velocity over the last kHistory
// posteriors (a fixed skip path, so the network learns the correction to a constant-velocity
// step rather than the step itself); the MLP sees the three newest posterior differences, v(H),
// and the last correction x_post - x_prior, all scaled by kFeatureScale and with yaw differences
// wrapped to [-pi, pi). The gain network is a GRU cell (hidden
// kGruHidden) fed the current innovation, the previous innovation and the last posterior change,
// followed by a linear layer and a sigmoid: a diagonal, non-negative gain, one per component.
// beta ramps from 0 to 1 over the first kBetaRampFrames updates of a track and halves with each
// consecutive miss (down to 0.1). Yaw innovations are wrapped, and a heading that differs from the
// prior by more than 90 degrees is flipped by pi first (AB3DMOT's orientation correction).
//
// LearnedKfWeights is a plain struct of the network's parameters (float, row-major); loading it
// from a file is dataset/'s job (learned_kf_io.h). Forward passes are pure functions of the
// weights and the track state and batch all tracks of a frame. Thread-compatible.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <vector>

namespace cdkf {
struct WorkspaceAccess;  // core/src/workspace_access.h
}  // namespace cdkf

namespace cdkf::filter {

inline constexpr int kStateDim = 7;  // x, y, z, yaw, l, w, h
inline constexpr int kHistory = 8;   // posteriors the residual predictor sees
// Features: 3 newest posterior differences, the mean velocity over the history, the last
// correction, the history fill.
inline constexpr int kResidualIn = 3 * kStateDim + kStateDim + kStateDim + 1;
inline constexpr int kResidualHidden = 32;
inline constexpr int kGainIn = 3 * kStateDim;  // innovation, previous innovation, last change
// A noise-aware gain also sees the measurement's expected error (the detection error model's
// sigma per component, as log(sigma / kFeatureScale)): its w_ih has kGainIn + kGainNoiseIn
// columns. Trained with cdkf-train --error-model; models/learned_kf_noise.bin.
inline constexpr int kGainNoiseIn = kStateDim;
inline constexpr int kGruHidden = 16;
inline constexpr int kBetaRampFrames = 3;
enum StateIndex { kX = 0, kY, kZ, kYaw, kL, kW, kH };

using State = Eigen::Matrix<double, kStateDim, 1>;

// Feature scale per state component (positions and angles per frame): features are divided by
// these and residual outputs multiplied by them.
inline const std::array<double, kStateDim> kFeatureScale = {1.0, 0.2, 1.0, 0.1, 0.3, 0.1, 0.1};

struct LearnedKfWeights {
  // Residual MLP: in -> hidden (tanh) -> hidden (tanh) -> 7.
  Eigen::MatrixXf w1, w2, w3;  // (hidden x in), (hidden x hidden), (7 x hidden)
  Eigen::VectorXf b1, b2, b3;
  // Gain: GRU cell (PyTorch gate order r, z, n), then linear -> 7, sigmoid.
  Eigen::MatrixXf w_ih, w_hh;  // (3 hidden x in), (3 hidden x hidden)
  Eigen::VectorXf b_ih, b_hh;  // (3 hidden)
  Eigen::MatrixXf w_out;       // (7 x hidden)
  Eigen::VectorXf b_out;

  // Shapes as above; an all-zero network (residual 0, gain 0.5) for tests.
  static LearnedKfWeights Zero(bool noise_input = false);
  // True when every matrix has the expected shape (either gain input width).
  bool ShapesValid() const;
  // True when the gain takes the measurement noise features (w_ih has the wider input).
  bool NoiseInput() const { return w_ih.cols() == kGainIn + kGainNoiseIn; }
};

// Per-track state of the learned filter.
struct LearnedTrackState {
  std::vector<State> posteriors;  // newest last, at most kHistory
  State last_prior = State::Zero();
  State last_innovation = State::Zero();
  Eigen::Matrix<float, kGruHidden, 1> gru = Eigen::Matrix<float, kGruHidden, 1>::Zero();
  int updates = 0;  // measurements absorbed
  int misses = 0;   // consecutive frames without one
  double beta = 0;  // scaling of the residual for the next prediction

  static LearnedTrackState Start(const State& first_measurement);
  const State& posterior() const { return posteriors.back(); }
};

// Scratch buffers of the batched steps, kept by the caller across frames and reused across calls,
// so that a frame's forward passes allocate nothing once the buffers have grown to the largest
// batch. Each buffer is used as a rows x n column-major view of its first rows * n entries: the
// same layout (and start alignment) as a fresh matrix of that shape, so the products and
// activations compute the same values as on freshly allocated matrices. Holds no state between
// calls. Opaque (the buffers are defined in learned_kf.cpp) and move-only; a moved-from workspace
// can be used again. Thread-compatible: one call at a time per workspace.
class LearnedKfWorkspace {
 public:
  LearnedKfWorkspace();
  ~LearnedKfWorkspace();
  LearnedKfWorkspace(LearnedKfWorkspace&&) noexcept;
  LearnedKfWorkspace& operator=(LearnedKfWorkspace&&) noexcept;

  struct Buffers;  // defined only in the .cpp: the buffers stay out of this header

 private:
  friend struct cdkf::WorkspaceAccess;
  std::unique_ptr<Buffers> buffers_;
};

// Batched steps over the tracks of a frame. Predict writes each track's prior (and keeps it for
// the next correction); Update corrects the tracks with measurements (nullptr = missed). The
// overloads with a workspace compute the same values without allocating.
void PredictBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                  std::vector<State>* priors);
void PredictBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                  std::vector<State>* priors, LearnedKfWorkspace* ws);
void UpdateBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                 const std::vector<const State*>& measurements);
void UpdateBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                 const std::vector<const State*>& measurements, LearnedKfWorkspace* ws);
// The same with each measurement's sigma (the detection error model's, in State order;
// sigmas[i] may be nullptr where measurements[i] is). REQUIRES: w.NoiseInput() == (sigmas !=
// nullptr).
void UpdateBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                 const std::vector<const State*>& measurements,
                 const std::vector<const State*>* sigmas, LearnedKfWorkspace* ws);

// The two networks on prepared feature columns (one column per track), exposed for tests that
// compare with libtorch.
Eigen::MatrixXf ResidualForward(const LearnedKfWeights& w, const Eigen::MatrixXf& features);
// Returns the gains (7 x n) and updates `hidden` (kGruHidden x n) in place.
Eigen::MatrixXf GainForward(const LearnedKfWeights& w, const Eigen::MatrixXf& features,
                            Eigen::MatrixXf* hidden);

// Feature vectors of one track (unscaled inputs are differences of states).
Eigen::Matrix<float, kResidualIn, 1> ResidualFeatures(const LearnedTrackState& t);
// The same, also returning MeanVelocity(t), which the features contain (scaled).
Eigen::Matrix<float, kResidualIn, 1> ResidualFeatures(const LearnedTrackState& t, State* velocity);
Eigen::Matrix<float, kGainIn, 1> GainFeatures(const LearnedTrackState& t, const State& innovation);
// The noise-aware gain's extra features: log(max(sigma, 1e-4) / kFeatureScale) per component.
Eigen::Matrix<float, kGainNoiseIn, 1> NoiseFeatures(const State& sigma);

// Mean velocity over the track's stored posteriors (zero with fewer than two).
State MeanVelocity(const LearnedTrackState& t);

// Wraps the yaw component of a state difference to [-pi, pi).
State WrapDiff(State d);

}  // namespace cdkf::filter
