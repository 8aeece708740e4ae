// DetectionErrorModel: how large a detection's localization error is expected to be, from what is
// known when it arrives, learned from data with ground truth.
//
// For each box component k (Box3D order: x, y, z, yaw, l, w, h) the model gives a standard
// deviation of the detection's error (detection - truth):
//
//   sigma_k = max(kMinSigma[k], exp(a_k + b_k * range + c_k * (1 - score)))   x, y, z [m], yaw
//   [rad] sigma_k = size_k * (the same)                                            l, w, h
//   (relative)
//
// with its own coefficients (a, b, c) per agent class: the ego (agent 0), whose boxes need no
// projection, and the cooperative agents (agent >= 1), whose boxes also carry the error of the
// pose that projects them. `range` [m] is the box centre's ground-plane distance from the sensor
// of the agent that detected it. Where an agent's pose is known (the service, the simulator) that
// is the range in the agent's own frame; where a data set gives the boxes already in the ego
// frame without the agent's pose (V2V4Real's files), the pipeline's ego_T_agent is the identity
// and the range is measured from the ego: a proxy that the fit sees as well, so the cooperative
// agent's coefficients absorb how far that agent usually is from the ego. Yaw errors are taken
// modulo pi (a heading reported backwards is an orientation flip, which the trackers correct,
// not a localization error).
//
// The fit (FitErrorModel) is the Gaussian maximum-likelihood fit of log sigma, linear in
// (1, range, 1 - score): a convex problem, solved by Newton's method, refitted `trim_iterations`
// times without the samples beyond `trim_sigmas` standard deviations of the current fit
// (mismatched pairs and gross detector errors would otherwise inflate every sigma), with the
// trimmed Gaussian's variance corrected for. The log keeps every sigma positive and lets score
// and range scale it; a sigma linear in the features, fitted to |e|, went negative for confident
// boxes and explained held-out V2V4Real errors worse than one constant per component.
// Pure computation; thread-safe.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "cdkf/geometry/box.h"
#include "cdkf/status.h"

namespace cdkf {

inline constexpr int kErrorDim = 7;  // x, y, z, yaw, l, w, h (Box3D order)
// Standard deviations of a box's error in the order of the trackers' measurement vector:
// x, y, z [m], yaw [rad], l, w, h [m] (absolute, after scaling by the box's size).
using ErrorSigma = Eigen::Matrix<double, kErrorDim, 1>;
enum ErrorComponent { kErrX = 0, kErrY, kErrZ, kErrYaw, kErrL, kErrW, kErrH };
inline constexpr std::array<const char*, kErrorDim> kErrorComponentNames = {"x", "y", "z", "yaw",
                                                                            "l", "w", "h"};
// Lower bound of each component's sigma (absolute for x, y, z [m] and yaw [rad], relative for
// l, w, h): no detector is that precise, and a zero would make a box infinitely trusted.
inline constexpr std::array<double, kErrorDim> kMinSigma = {0.02,  0.01,  0.02, 0.005,
                                                            0.005, 0.005, 0.005};

// log sigma = a + b range + c (1 - score), before the floor.
struct SigmaLine {
  double a = 0;  // log of [m], [rad] or a relative size
  double b = 0;  // [1/m] per metre of range
  double c = 0;  // per unit of missing score
  friend bool operator==(const SigmaLine&, const SigmaLine&) = default;
};

struct AgentErrorModel {
  std::array<SigmaLine, kErrorDim> line;
  int samples = 0;  // detections the fit used (after trimming)
  friend bool operator==(const AgentErrorModel&, const AgentErrorModel&) = default;
};

// The ego's and the cooperative agents' models.
struct DetectionErrorModel {
  AgentErrorModel ego;
  AgentErrorModel cooperative;

  // The standard deviations of a detection by `agent` (0 = the ego) whose centre is `range` [m]
  // from that agent's sensor, with detector score `score` and box `box` (its l, w, h scale the
  // size components).
  ErrorSigma Sigma(int agent, double range, double score, const Box3D& box) const;

  friend bool operator==(const DetectionErrorModel&, const DetectionErrorModel&) = default;
};

// The error model that stands for "every detection alike": sigma 1 for every position and yaw
// component of every agent (what AB3DMOT's R = I assumes), 1 x the size for l, w, h.
DetectionErrorModel UniformErrorModel();

// One detection matched to its ground truth.
struct ErrorSample {
  int agent = 0;     // 0 = the ego
  double range = 0;  // [m] from the detecting agent's sensor (see above)
  double score = 0;  // detector confidence
  Box3D detection;   // in the frame the model is used in (the ego frame)
  Box3D truth;
};

// The residual detection - truth in ErrorSigma order, yaw modulo pi in [-pi/2, pi/2), sizes
// relative to the detection's size.
ErrorSigma ErrorResidual(const Box3D& detection, const Box3D& truth);

struct ErrorFitOptions {
  int trim_iterations = 3;
  double trim_sigmas = 3.0;
  int min_samples = 30;  // per agent class; fewer is an InvalidArgument
  // Fit the cooperative agents' range coefficient (b). Off for data sets whose cooperative
  // ranges are measured from the ego (no agent poses): there the range from the ego tells little
  // of the range from the agent's own sensor, and on V2V4Real a range term fitted on it explained
  // held-out sequences worse than none (cdkf fit-errors reports both).
  bool cooperative_range = true;
};

// Fits both agent classes. InvalidArgument when a class has fewer than min_samples samples.
Result<DetectionErrorModel> FitErrorModel(const std::vector<ErrorSample>& samples,
                                          const ErrorFitOptions& options = {});

// How well a model explains held-out samples, per agent class and component.
struct ErrorCalibration {
  int samples = 0;
  ErrorSigma rms_error = ErrorSigma::Zero();      // sqrt(mean e^2), the empirical spread
  ErrorSigma rms_sigma = ErrorSigma::Zero();      // sqrt(mean sigma^2), the predicted spread
  ErrorSigma within_1sigma = ErrorSigma::Zero();  // share of |e| <= sigma (0.683 if Gaussian)
  ErrorSigma mean_nll = ErrorSigma::Zero();       // mean Gaussian negative log-likelihood
};
// [0] the ego's samples, [1] the cooperative agents'.
std::array<ErrorCalibration, 2> CalibrateErrorModel(const DetectionErrorModel& model,
                                                    const std::vector<ErrorSample>& samples);

}  // namespace cdkf
