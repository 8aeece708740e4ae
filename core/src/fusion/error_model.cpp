#include "cdkf/fusion/error_model.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace cdkf {

namespace {

constexpr double kPi = std::numbers::pi;
double BoxSize(const Box3D& b, int k) {
  switch (k) {
    case kErrL:
      return b.l;
    case kErrW:
      return b.w;
    case kErrH:
      return b.h;
    default:
      return 1.0;
  }
}

double LineSigma(const SigmaLine& line, int k, double range, double score) {
  return std::max(kMinSigma[k], std::exp(line.a + line.b * range + line.c * (1 - score)));
}

// Maximum-likelihood fit of log sigma = theta . f, f = (1, range, 1 - score), to the kept
// residuals e: the negative log-likelihood sum_i theta . f_i + e_i^2 exp(-2 theta . f_i) / 2 is
// convex in theta, so Newton's method from the constant fit converges (a few steps; the step is
// halved while it does not descend).
SigmaLine FitLine(const std::vector<const ErrorSample*>& samples,
                  const std::vector<ErrorSigma>& residual, const std::vector<char>& keep, int k,
                  bool use_range) {
  std::vector<Eigen::Vector3d> f;
  std::vector<double> e2;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!keep[i]) continue;
    f.emplace_back(1.0, use_range ? samples[i]->range : 0.0, 1 - samples[i]->score);
    e2.push_back(std::max(residual[i][k] * residual[i][k], 1e-12));
  }
  double mean_e2 = 0;
  for (double v : e2) mean_e2 += v;
  mean_e2 /= static_cast<double>(std::max<size_t>(e2.size(), 1));
  Eigen::Vector3d theta(0.5 * std::log(std::max(mean_e2, 1e-12)), 0, 0);
  auto nll = [&](const Eigen::Vector3d& t) {
    double sum = 0;
    for (size_t i = 0; i < f.size(); ++i) {
      const double u = t.dot(f[i]);
      sum += u + 0.5 * e2[i] * std::exp(-2 * u);
    }
    return sum;
  };
  double current = nll(theta);
  for (int it = 0; it < 50; ++it) {
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    Eigen::Matrix3d hess = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < f.size(); ++i) {
      const double w = e2[i] * std::exp(-2 * theta.dot(f[i]));  // e^2 / sigma^2
      grad += (1 - w) * f[i];
      hess += 2 * w * f[i] * f[i].transpose();
    }
    hess.diagonal() += Eigen::Vector3d::Constant(1e-9 * hess(0, 0));
    Eigen::Vector3d step = hess.ldlt().solve(grad);
    double scale = 1;
    Eigen::Vector3d next = theta - step;
    double value = nll(next);
    while (!(value <= current) && scale > 1e-6) {
      scale *= 0.5;
      next = theta - scale * step;
      value = nll(next);
    }
    if (!(value <= current)) break;
    const double gain = current - value;
    theta = next;
    current = value;
    if (gain < 1e-10 * std::abs(current) + 1e-12) break;
  }
  return SigmaLine{theta[0], theta[1], theta[2]};
}

Result<AgentErrorModel> FitAgent(const std::vector<const ErrorSample*>& samples,
                                 const ErrorFitOptions& options, bool use_range, const char* who) {
  if (static_cast<int>(samples.size()) < options.min_samples) {
    return Status::InvalidArgument(
        std::string("error model: ") + who + ": " + std::to_string(samples.size()) +
        " matched detections, need at least " + std::to_string(options.min_samples));
  }
  std::vector<ErrorSigma> residual(samples.size());
  for (size_t i = 0; i < samples.size(); ++i)
    residual[i] = ErrorResidual(samples[i]->detection, samples[i]->truth);
  AgentErrorModel model;
  int kept_min = static_cast<int>(samples.size());
  for (int k = 0; k < kErrorDim; ++k) {
    std::vector<char> keep(samples.size(), 1);
    SigmaLine line = FitLine(samples, residual, keep, k, use_range);
    for (int it = 0; it < options.trim_iterations; ++it) {
      for (size_t i = 0; i < samples.size(); ++i) {
        const double s = LineSigma(line, k, samples[i]->range, samples[i]->score);
        keep[i] = std::abs(residual[i][k]) <= options.trim_sigmas * s;
      }
      line = FitLine(samples, residual, keep, k, use_range);
    }
    // A Gaussian cut at t sigma keeps the variance 1 - 2 t phi(t) / (2 Phi(t) - 1) of the whole:
    // the fitted sigma is scaled back up by its square root.
    if (options.trim_iterations > 0) {
      const double t = options.trim_sigmas;
      const double phi = std::exp(-t * t / 2) / std::sqrt(2 * kPi);
      const double kept_variance = 1 - 2 * t * phi / std::erf(t / std::sqrt(2.0));
      line.a -= 0.5 * std::log(kept_variance);
    }
    model.line[k] = line;
    kept_min = std::min(kept_min, static_cast<int>(std::count(keep.begin(), keep.end(), 1)));
  }
  model.samples = kept_min;
  return model;
}

}  // namespace

ErrorSigma DetectionErrorModel::Sigma(int agent, double range, double score,
                                      const Box3D& box) const {
  const AgentErrorModel& m = agent == 0 ? ego : cooperative;
  ErrorSigma s;
  for (int k = 0; k < kErrorDim; ++k)
    s[k] = LineSigma(m.line[k], k, range, score) * BoxSize(box, k);
  return s;
}

DetectionErrorModel UniformErrorModel() {
  DetectionErrorModel m;
  for (int k = 0; k < kErrorDim; ++k) {
    m.ego.line[k] = SigmaLine{0, 0, 0};  // exp(0) = 1
    m.cooperative.line[k] = SigmaLine{0, 0, 0};
  }
  return m;
}

ErrorSigma ErrorResidual(const Box3D& d, const Box3D& t) {
  ErrorSigma e;
  e[kErrX] = d.x - t.x;
  e[kErrY] = d.y - t.y;
  e[kErrZ] = d.z - t.z;
  // Modulo pi into [-pi/2, pi/2).
  double dyaw = std::remainder(d.yaw - t.yaw, kPi);
  if (dyaw >= kPi / 2) dyaw -= kPi;
  e[kErrYaw] = dyaw;
  e[kErrL] = (d.l - t.l) / d.l;
  e[kErrW] = (d.w - t.w) / d.w;
  e[kErrH] = (d.h - t.h) / d.h;
  return e;
}

Result<DetectionErrorModel> FitErrorModel(const std::vector<ErrorSample>& samples,
                                          const ErrorFitOptions& options) {
  std::vector<const ErrorSample*> ego, cooperative;
  for (const ErrorSample& s : samples) (s.agent == 0 ? ego : cooperative).push_back(&s);
  DetectionErrorModel model;
  CDKF_ASSIGN_OR_RETURN(model.ego, FitAgent(ego, options, true, "ego (agent 0)"));
  CDKF_ASSIGN_OR_RETURN(model.cooperative, FitAgent(cooperative, options, options.cooperative_range,
                                                    "cooperative agents (agent >= 1)"));
  return model;
}

std::array<ErrorCalibration, 2> CalibrateErrorModel(const DetectionErrorModel& model,
                                                    const std::vector<ErrorSample>& samples) {
  std::array<ErrorCalibration, 2> out;
  for (const ErrorSample& s : samples) {
    ErrorCalibration& c = out[s.agent == 0 ? 0 : 1];
    const ErrorSigma e = ErrorResidual(s.detection, s.truth);
    const ErrorSigma sigma = model.Sigma(s.agent, s.range, s.score, s.detection);
    ++c.samples;
    for (int k = 0; k < kErrorDim; ++k) {
      // Sizes were scaled into metres by Sigma; compare with the residual in metres too.
      const double ek = e[k] * BoxSize(s.detection, k);
      c.rms_error[k] += ek * ek;
      c.rms_sigma[k] += sigma[k] * sigma[k];
      c.within_1sigma[k] += std::abs(ek) <= sigma[k] ? 1 : 0;
      c.mean_nll[k] +=
          0.5 * (ek * ek) / (sigma[k] * sigma[k]) + std::log(sigma[k]) + 0.5 * std::log(2 * kPi);
    }
  }
  for (ErrorCalibration& c : out) {
    if (c.samples == 0) continue;
    const double n = c.samples;
    c.rms_error = (c.rms_error / n).cwiseSqrt();
    c.rms_sigma = (c.rms_sigma / n).cwiseSqrt();
    c.within_1sigma /= n;
    c.mean_nll /= n;
  }
  return out;
}

}  // namespace cdkf
