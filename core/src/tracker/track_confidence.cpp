#include "cdkf/tracker/track_confidence.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/check.h"
#include "cdkf/geometry/iou.h"

namespace cdkf::tracker {

namespace {

// Below this the standard deviation of an input is taken as zero (a constant input): its scale
// stays 1, so its standardized value is 0 and the penalty drives its weight to 0.
constexpr double kMinScale = 1e-12;
// Probabilities in the log-loss are held to [kProbFloor, 1 - kProbFloor].
constexpr double kProbFloor = 1e-12;
// Step halvings of one Newton step before the fit gives up on decreasing the objective.
constexpr int kMaxHalvings = 40;

double Sigmoid(double z) {
  if (z >= 0) return 1 / (1 + std::exp(-z));
  const double e = std::exp(z);
  return e / (1 + e);
}

// log(1 + exp(z)) without overflow.
double Softplus(double z) { return z > 0 ? z + std::log1p(std::exp(-z)) : std::log1p(std::exp(z)); }

using Design = Eigen::Matrix<double, Eigen::Dynamic, kConfidenceDim + 1>;
using Params = Eigen::Matrix<double, kConfidenceDim + 1, 1>;  // weights, then the bias
using Hessian = Eigen::Matrix<double, kConfidenceDim + 1, kConfidenceDim + 1>;

// Mean log-loss + (l2 / 2) |w|^2 of the parameters on the standardized design x (last column 1).
double Objective(const Design& x, const Eigen::VectorXd& y, const Params& theta, double l2) {
  const Eigen::VectorXd z = x * theta;
  double loss = 0;
  for (Eigen::Index i = 0; i < z.size(); ++i) loss += Softplus(z[i]) - y[i] * z[i];
  return loss / static_cast<double>(z.size()) +
         0.5 * l2 * theta.head<kConfidenceDim>().squaredNorm();
}

}  // namespace

ConfidenceVec ConfidenceInputs(const TrackConfidenceFeatures& f) {
  ConfidenceVec u;
  u[kLogHits] = std::log1p(std::max(f.hits, 0.0));
  u[kTimeSinceUpdate] = f.time_since_update;
  u[kLogAge] = std::log1p(std::max(f.age, 0.0));
  u[kAgents] = f.agents;
  u[kScore] = f.score;
  u[kCentreSigma] = f.centre_sigma;
  u[kRange] = f.range;
  return u;
}

bool TrackConfidenceModel::Valid() const {
  return mean.allFinite() && scale.allFinite() && weight.allFinite() && std::isfinite(bias) &&
         (scale.array() > 0).all();
}

double TrackConfidenceModel::Logit(const TrackConfidenceFeatures& f) const {
  const ConfidenceVec z = (ConfidenceInputs(f) - mean).cwiseQuotient(scale);
  return bias + weight.dot(z);
}

double TrackConfidenceModel::Probability(const TrackConfidenceFeatures& f) const {
  const double z = Logit(f);
  if (std::isnan(z)) return 0;
  return Sigmoid(z);
}

Result<TrackConfidenceModel> FitTrackConfidence(const std::vector<ConfidenceSample>& samples,
                                                const ConfidenceFitOptions& options) {
  if (!(options.l2 > 0) || !std::isfinite(options.l2))
    return Status::InvalidArgument("confidence fit: l2 must be > 0 and finite");
  if (options.max_iterations < 1)
    return Status::InvalidArgument("confidence fit: max_iterations must be >= 1");
  if (!(options.tolerance > 0))
    return Status::InvalidArgument("confidence fit: tolerance must be > 0");
  if (samples.empty()) return Status::InvalidArgument("confidence fit: no samples");
  const Eigen::Index n = static_cast<Eigen::Index>(samples.size());
  Design x(n, kConfidenceDim + 1);
  Eigen::VectorXd y(n);
  int64_t trues = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const ConfidenceVec u = ConfidenceInputs(samples[static_cast<size_t>(i)].features);
    if (!u.allFinite()) {
      return Status::InvalidArgument("confidence fit: sample " + std::to_string(i) +
                                     ": a feature is not finite");
    }
    x.row(i).head<kConfidenceDim>() = u.transpose();
    x(i, kConfidenceDim) = 1;
    y[i] = samples[static_cast<size_t>(i)].label ? 1 : 0;
    trues += samples[static_cast<size_t>(i)].label ? 1 : 0;
  }
  if (trues == 0 || trues == n) {
    return Status::InvalidArgument("confidence fit: every sample has the label " +
                                   std::string(trues == 0 ? "false" : "true") +
                                   "; a probability needs both");
  }
  TrackConfidenceModel model;
  const double inv_n = 1.0 / static_cast<double>(n);
  for (int k = 0; k < kConfidenceDim; ++k) {
    const double m = x.col(k).sum() * inv_n;
    const double var = (x.col(k).array() - m).square().sum() * inv_n;
    model.mean[k] = m;
    model.scale[k] = std::sqrt(var) > kMinScale ? std::sqrt(var) : 1.0;
    x.col(k) = (x.col(k).array() - m) / model.scale[k];
  }
  // Start at the base rate's log-odds: the optimum of the bias alone.
  const double rate = static_cast<double>(trues) * inv_n;
  Params theta = Params::Zero();
  theta[kConfidenceDim] = std::log(rate / (1 - rate));
  double objective = Objective(x, y, theta, options.l2);
  Hessian penalty = Hessian::Zero();
  penalty.diagonal().head<kConfidenceDim>().setConstant(options.l2);
  for (int iter = 0; iter < options.max_iterations; ++iter) {
    const Eigen::VectorXd z = x * theta;
    Eigen::VectorXd p(n), w(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      p[i] = Sigmoid(z[i]);
      w[i] = p[i] * (1 - p[i]);
    }
    Params gradient = x.transpose() * (p - y) * inv_n;
    gradient.head<kConfidenceDim>() += options.l2 * theta.head<kConfidenceDim>();
    // The bias's diagonal has no penalty; mean(w) > 0 keeps it positive unless every
    // probability saturated, which the tiny ridge below covers.
    Hessian h = x.transpose() * w.asDiagonal() * x * inv_n + penalty;
    h.diagonal().array() += 1e-12;
    const Eigen::LDLT<Hessian> ldlt(h);
    if (ldlt.info() != Eigen::Success)
      return Status::Internal("confidence fit: the Hessian could not be factorised");
    Params step = ldlt.solve(-gradient);
    if (!step.allFinite()) return Status::Internal("confidence fit: Newton step is not finite");
    double t = 1;
    Params next = theta + step;
    double next_objective = Objective(x, y, next, options.l2);
    for (int halving = 0; halving < kMaxHalvings && !(next_objective <= objective); ++halving) {
      t *= 0.5;
      next = theta + t * step;
      next_objective = Objective(x, y, next, options.l2);
    }
    if (!(next_objective <= objective)) break;  // no descent left at this precision
    theta = next;
    objective = next_objective;
    if ((t * step).cwiseAbs().maxCoeff() < options.tolerance) {
      model.weight = theta.head<kConfidenceDim>();
      model.bias = theta[kConfidenceDim];
      return model;
    }
  }
  // A step that can no longer decrease the objective has reached it to rounding: accept it when
  // the gradient is small, otherwise Newton did not converge.
  const Eigen::VectorXd z = x * theta;
  Eigen::VectorXd p(n);
  for (Eigen::Index i = 0; i < n; ++i) p[i] = Sigmoid(z[i]);
  Params gradient = x.transpose() * (p - y) * inv_n;
  gradient.head<kConfidenceDim>() += options.l2 * theta.head<kConfidenceDim>();
  if (gradient.cwiseAbs().maxCoeff() > 1e-6) {
    return Status::Internal("confidence fit: Newton did not converge in " +
                            std::to_string(options.max_iterations) + " steps");
  }
  model.weight = theta.head<kConfidenceDim>();
  model.bias = theta[kConfidenceDim];
  return model;
}

namespace {
// The log-loss and Brier sums (and their constant predictor's) divided by the samples.
void SumsToMeans(ConfidenceCalibration* c) {
  if (c->samples == 0) return;
  const double inv = 1.0 / static_cast<double>(c->samples);
  c->log_loss *= inv;
  c->brier *= inv;
  c->log_loss_constant *= inv;
  c->brier_constant *= inv;
}
}  // namespace

ConfidenceCalibration CalibrateTrackConfidence(const TrackConfidenceModel& model,
                                               const std::vector<ConfidenceSample>& samples,
                                               double base_rate) {
  ConfidenceCalibration c;
  c.samples = static_cast<int64_t>(samples.size());
  c.base_rate = base_rate;
  std::array<int64_t, kReliabilityBins> trues{};
  const double q = std::clamp(base_rate, kProbFloor, 1 - kProbFloor);
  for (const ConfidenceSample& s : samples) {
    const double prob = model.Probability(s.features);
    const int bin = std::min(kReliabilityBins - 1, static_cast<int>(prob * kReliabilityBins));
    ReliabilityBin& b = c.bins[static_cast<size_t>(bin)];
    b.count += 1;
    b.mean_predicted += prob;
    trues[static_cast<size_t>(bin)] += s.label ? 1 : 0;
    const double y = s.label ? 1 : 0;
    const double pc = std::clamp(prob, kProbFloor, 1 - kProbFloor);
    c.log_loss -= s.label ? std::log(pc) : std::log(1 - pc);
    c.brier += (prob - y) * (prob - y);
    c.log_loss_constant -= s.label ? std::log(q) : std::log(1 - q);
    c.brier_constant += (base_rate - y) * (base_rate - y);
  }
  for (int k = 0; k < kReliabilityBins; ++k) {
    ReliabilityBin& b = c.bins[static_cast<size_t>(k)];
    if (b.count == 0) continue;
    b.mean_predicted /= static_cast<double>(b.count);
    b.observed_rate =
        static_cast<double>(trues[static_cast<size_t>(k)]) / static_cast<double>(b.count);
  }
  SumsToMeans(&c);
  return c;
}

ConfidenceCalibration PoolCalibrations(const std::vector<ConfidenceCalibration>& parts) {
  ConfidenceCalibration pooled;
  for (const ConfidenceCalibration& c : parts) {
    const double n = static_cast<double>(c.samples);
    pooled.samples += c.samples;
    pooled.base_rate += n * c.base_rate;
    pooled.log_loss += n * c.log_loss;
    pooled.brier += n * c.brier;
    pooled.log_loss_constant += n * c.log_loss_constant;
    pooled.brier_constant += n * c.brier_constant;
    for (size_t k = 0; k < pooled.bins.size(); ++k) {
      const ReliabilityBin& b = c.bins[k];
      const double m = static_cast<double>(b.count);
      pooled.bins[k].count += b.count;
      pooled.bins[k].mean_predicted += m * b.mean_predicted;
      pooled.bins[k].observed_rate += m * b.observed_rate;
    }
  }
  if (pooled.samples > 0) pooled.base_rate /= static_cast<double>(pooled.samples);
  SumsToMeans(&pooled);
  for (ReliabilityBin& b : pooled.bins) {
    if (b.count == 0) continue;
    b.mean_predicted /= static_cast<double>(b.count);
    b.observed_rate /= static_cast<double>(b.count);
  }
  return pooled;
}

TrackConfidenceFeatures FeaturesOf(const TrackOutput& track) {
  TrackConfidenceFeatures f;
  f.hits = track.hits;
  f.time_since_update = track.time_since_update;
  f.age = track.age;
  f.agents = track.info.agents;
  f.score = track.info.score;
  f.centre_sigma = track.info.sigma.head<3>().norm();
  f.range = std::hypot(track.box.x, track.box.z);
  return f;
}

void ApplyTrackConfidence(const TrackConfidenceParams& params, std::vector<TrackOutput>* tracks,
                          std::unordered_set<int>* confirmed) {
  if (!params.model) return;
  const bool hold = params.hold_until_confirmed;
  CDKF_CHECK(!hold || confirmed != nullptr);
  if (hold) {  // aged-out tracks leave the set (ids are never given twice in a pipeline)
    std::unordered_set<int> present;
    for (const TrackOutput& t : *tracks) present.insert(t.id);
    for (auto it = confirmed->begin(); it != confirmed->end();)
      it = present.count(*it) ? std::next(it) : confirmed->erase(it);
  }
  size_t kept = 0;
  for (size_t i = 0; i < tracks->size(); ++i) {
    TrackOutput& t = (*tracks)[i];
    const double p = params.model->Probability(FeaturesOf(t));
    if (p < params.min_probability && !(hold && confirmed->count(t.id))) continue;
    if (hold) confirmed->insert(t.id);
    t.info.score = p;
    if (kept != i) (*tracks)[kept] = std::move(t);
    ++kept;
  }
  tracks->resize(kept);
}

std::vector<bool> MatchTracksToTruth(const std::vector<TrackOutput>& tracks,
                                     const std::vector<Box3D>& truth, double min_iou) {
  std::vector<bool> matched(tracks.size(), false);
  if (tracks.empty() || truth.empty()) return matched;
  Eigen::MatrixXd cost(static_cast<Eigen::Index>(tracks.size()),
                       static_cast<Eigen::Index>(truth.size()));
  for (size_t i = 0; i < tracks.size(); ++i)
    for (size_t j = 0; j < truth.size(); ++j)
      cost(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          -Iou3d(tracks[i].box, truth[j]);
  for (const Assignment& a : LinearSumAssignment(cost))
    if (-cost(a.row, a.col) >= min_iou) matched[static_cast<size_t>(a.row)] = true;
  return matched;
}

}  // namespace cdkf::tracker
