// The two motion models of Ab3dmotTracker (TrackMotion in ab3dmot.h): AB3DMOT's constant-velocity
// Kalman filter and the learned filter of core/filter/learned_kf.h.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "cdkf/check.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::tracker {

namespace {

constexpr double kPi = std::numbers::pi;
using T = Ab3dmotTracker;

// AB3DMOT's orientation_correction: returns the track yaw moved so that it differs from the
// observed yaw by less than 90 degrees (the observation itself is only wrapped).
std::pair<double, double> OrientationCorrection(double theta_pre, double theta_obs) {
  theta_pre = WrapAngleAb3dmot(theta_pre);
  theta_obs = WrapAngleAb3dmot(theta_obs);
  const double diff = std::abs(theta_obs - theta_pre);
  if (diff > kPi / 2.0 && diff < kPi * 3 / 2.0) {
    theta_pre += kPi;
    theta_pre = WrapAngleAb3dmot(theta_pre);
  }
  if (std::abs(theta_obs - theta_pre) >= kPi * 3 / 2.0) {
    if (theta_obs > 0) {
      theta_pre += kPi * 2;
    } else {
      theta_pre -= kPi * 2;
    }
  }
  return {theta_pre, theta_obs};
}

// The box of a detection as the first seven state entries (x, y, z, yaw, l, w, h), the rest 0.
KalmanState StateOf(const Detection& det) {
  KalmanState x = KalmanState::Zero();
  x[T::kX] = det.box.x;
  x[T::kY] = det.box.y;
  x[T::kZ] = det.box.z;
  x[T::kYaw] = det.box.yaw;
  x[T::kL] = det.box.l;
  x[T::kW] = det.box.w;
  x[T::kH] = det.box.h;
  return x;
}

// AB3DMOT's filter: x = F x, P = F P F^T + Q to predict; the Kalman update of the box with
// R = r I, or R = noise_scale diag(sigma^2) of the detection's error model.
class ConstantVelocityMotion final : public TrackMotion {
 public:
  explicit ConstantVelocityMotion(const Ab3dmotParams& params) : params_(params) {
    q_.setIdentity();
    q_ *= params_.q_box;
    q_.block<3, 3>(T::kVx, T::kVx) = Eigen::Matrix3d::Identity() * params_.q_velocity;
  }

  void Start(const Detection& first, TrackMotionState* s) override {
    s->x = StateOf(first);
    s->p.setIdentity();
    s->p *= params_.p0_box;
    s->p.block<3, 3>(T::kVx, T::kVx) = Eigen::Matrix3d::Identity() * params_.p0_velocity;
  }

  void Predict(const std::vector<TrackMotionState*>& tracks) override {
    for (TrackMotionState* s : tracks) {
      KalmanPredictConstantVelocity(q_, &s->x, &s->p);
      s->x[T::kYaw] = WrapAngleAb3dmot(s->x[T::kYaw]);
    }
  }

  void Correct(const std::vector<TrackMotionState*>& tracks,
               const std::vector<const Detection*>& measurements) override {
    for (size_t i = 0; i < tracks.size(); ++i) {
      if (measurements[i] == nullptr) continue;
      TrackMotionState& s = *tracks[i];
      const Detection& det = *measurements[i];
      const auto [yaw_pre, yaw_obs] = OrientationCorrection(s.x[T::kYaw], det.box.yaw);
      s.x[T::kYaw] = yaw_pre;
      KalmanMeasurement z;
      z << det.box.x, det.box.y, det.box.z, yaw_obs, det.box.l, det.box.w, det.box.h;
      if (params_.per_detection_noise && det.sigma[0] > 0) {
        const KalmanMeasurement r = params_.noise_scale * det.sigma.array().square().matrix();
        KalmanUpdateBox(z, r, &s.x, &s.p);
      } else {
        KalmanUpdateBox(z, params_.r, &s.x, &s.p);
      }
      s.x[T::kYaw] = WrapAngleAb3dmot(s.x[T::kYaw]);
    }
  }

  bool SequentialUpdates() const override { return true; }

 private:
  Ab3dmotParams params_;
  KalmanCovariance q_;
};

// The learned filter (paper Eqs. 1-3): the box part of x follows its prior and posterior.
class LearnedMotion final : public TrackMotion {
 public:
  explicit LearnedMotion(std::shared_ptr<const filter::LearnedKfWeights> weights)
      : weights_(std::move(weights)) {
    CDKF_CHECK(weights_ && weights_->ShapesValid());
  }

  void Start(const Detection& first, TrackMotionState* s) override {
    s->x = StateOf(first);
    s->learned = filter::LearnedTrackState::Start(s->x.head<filter::kStateDim>());
  }

  void Predict(const std::vector<TrackMotionState*>& tracks) override {
    Gather(tracks);
    filter::PredictBatch(*weights_, states_, &priors_, &ws_);  // one batched forward pass
    for (size_t i = 0; i < tracks.size(); ++i) tracks[i]->x.head<filter::kStateDim>() = priors_[i];
  }

  void Correct(const std::vector<TrackMotionState*>& tracks,
               const std::vector<const Detection*>& measurements) override {
    Gather(tracks);
    const bool noise = weights_->NoiseInput();
    z_.resize(tracks.size());
    z_ptr_.assign(tracks.size(), nullptr);  // nullptr: missed, the posterior is the prior
    sigma_ptr_.assign(tracks.size(), nullptr);
    for (size_t i = 0; i < tracks.size(); ++i) {
      if (measurements[i] == nullptr) continue;
      const Box3D& b = measurements[i]->box;
      z_[i] << b.x, b.y, b.z, b.yaw, b.l, b.w, b.h;
      z_ptr_[i] = &z_[i];
      // ErrorSigma and filter::State share the component order (x, y, z, yaw, l, w, h).
      if (noise) sigma_ptr_[i] = &measurements[i]->sigma;
    }
    filter::UpdateBatch(*weights_, states_, z_ptr_, noise ? &sigma_ptr_ : nullptr, &ws_);
    for (TrackMotionState* s : tracks) s->x.head<filter::kStateDim>() = s->learned.posterior();
  }

  // The gain network's state advances once per measurement: one update a frame.
  bool SequentialUpdates() const override { return false; }

 private:
  void Gather(const std::vector<TrackMotionState*>& tracks) {
    states_.clear();
    for (TrackMotionState* s : tracks) states_.push_back(&s->learned);
  }

  std::shared_ptr<const filter::LearnedKfWeights> weights_;
  // Scratch of the batched calls (no state between frames).
  std::vector<filter::LearnedTrackState*> states_;
  std::vector<filter::State> priors_, z_;
  std::vector<const filter::State*> z_ptr_, sigma_ptr_;
  filter::LearnedKfWorkspace ws_;
};

}  // namespace

std::unique_ptr<TrackMotion> MakeTrackMotion(const Ab3dmotParams& params) {
  if (params.motion == MotionModel::kLearned)
    return std::make_unique<LearnedMotion>(params.learned);
  return std::make_unique<ConstantVelocityMotion>(params);
}

}  // namespace cdkf::tracker
