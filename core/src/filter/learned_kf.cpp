#include "cdkf/filter/learned_kf.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cdkf/check.h"
#include "cdkf/geometry/box.h"
#include "workspace_access.h"

namespace cdkf::filter {

struct LearnedKfWorkspace::Buffers {
  Eigen::MatrixXf x, h1, h2, out;              // residual MLP: features, hidden layers, output
  Eigen::MatrixXf gx, gi, gh, hidden, logits;  // gain GRU: features, gates, state, logits
  Eigen::MatrixXf r, z, nn;                    // gain GRU: reset, update and candidate gates
  std::vector<int> measured;
  std::vector<State> innovation, velocity;
};

LearnedKfWorkspace::LearnedKfWorkspace() = default;
LearnedKfWorkspace::~LearnedKfWorkspace() = default;
LearnedKfWorkspace::LearnedKfWorkspace(LearnedKfWorkspace&&) noexcept = default;
LearnedKfWorkspace& LearnedKfWorkspace::operator=(LearnedKfWorkspace&&) noexcept = default;

namespace {

using Buffers = WorkspaceAccess::Buffers<LearnedKfWorkspace>;

constexpr double kPi = std::numbers::pi;

// std::remainder(a, 2 pi), skipping the library call where its result is a itself: the IEEE
// remainder is exact, a - n 2 pi with n the integer nearest a / (2 pi) (ties to even), and
// |a| <= pi (2 pi is kPi doubled exactly) gives n = 0. Angles and their differences are usually
// in that range.
double Remainder2Pi(double a) { return std::abs(a) <= kPi ? a : std::remainder(a, 2 * kPi); }

using MatView = Eigen::Map<Eigen::MatrixXf, Eigen::AlignedMax>;

// A rows x cols view of the first rows * cols entries of `buf` (grown when too small): laid out
// and aligned as a fresh Eigen::MatrixXf(rows, cols), so Eigen takes the same kernels on it.
MatView View(Eigen::MatrixXf* buf, int rows, int cols) {
  if (buf->size() < static_cast<Eigen::Index>(rows) * cols) buf->resize(rows, cols);
  return MatView(buf->data(), rows, cols);
}

// ResidualForward on views: the same expressions, evaluated into the workspace.
void ResidualForwardInto(const LearnedKfWeights& w, const MatView& x, int n, Buffers* ws,
                         MatView* out) {
  // The bias and the activation in two passes, so that tanh runs on whole packets (tanh of the
  // float sum either way; Eigen's float tanh is the same rational function on packets and
  // scalars).
  MatView h1 = View(&ws->h1, kResidualHidden, n);
  h1.noalias() = w.w1 * x;
  h1.colwise() += w.b1;
  h1.array() = h1.array().tanh();
  MatView h2 = View(&ws->h2, kResidualHidden, n);
  h2.noalias() = w.w2 * h1;
  h2.colwise() += w.b2;
  h2.array() = h2.array().tanh();
  out->noalias() = w.w3 * h2;
  out->colwise() += w.b3;
}

// GainForward on views: writes the gains to *gains and updates *hidden in place.
void GainForwardInto(const LearnedKfWeights& w, const MatView& x, int n, Buffers* ws,
                     MatView* hidden, MatView* gains) {
  const int H = kGruHidden;
  MatView gi = View(&ws->gi, 3 * H, n);
  gi.noalias() = w.w_ih * x;
  gi.colwise() += w.b_ih;
  MatView gh = View(&ws->gh, 3 * H, n);
  gh.noalias() = w.w_hh * *hidden;
  gh.colwise() += w.b_hh;
  MatView r = View(&ws->r, H, n);
  MatView z = View(&ws->z, H, n);
  MatView nn = View(&ws->nn, H, n);
  r.array() = (gi.topRows(H) + gh.topRows(H)).array().logistic();
  z.array() = (gi.middleRows(H, H) + gh.middleRows(H, H)).array().logistic();
  nn.array() = (gi.bottomRows(H).array() + r.array() * gh.bottomRows(H).array()).tanh();
  hidden->array() = (1 - z.array()) * nn.array() + z.array() * hidden->array();
  MatView logits = View(&ws->logits, kStateDim, n);
  logits.noalias() = w.w_out * *hidden;
  logits.colwise() += w.b_out;
  gains->array() = logits.array().logistic();
}

}  // namespace

State WrapDiff(State d) {
  d[kYaw] = WrapAngleAb3dmot(Remainder2Pi(d[kYaw]));
  return d;
}

State MeanVelocity(const LearnedTrackState& t) {
  const auto& p = t.posteriors;
  if (p.size() < 2) return State::Zero();
  return WrapDiff(p.back() - p.front()) / static_cast<double>(p.size() - 1);
}

LearnedKfWeights LearnedKfWeights::Zero(bool noise_input) {
  LearnedKfWeights w;
  w.w1 = Eigen::MatrixXf::Zero(kResidualHidden, kResidualIn);
  w.b1 = Eigen::VectorXf::Zero(kResidualHidden);
  w.w2 = Eigen::MatrixXf::Zero(kResidualHidden, kResidualHidden);
  w.b2 = Eigen::VectorXf::Zero(kResidualHidden);
  w.w3 = Eigen::MatrixXf::Zero(kStateDim, kResidualHidden);
  w.b3 = Eigen::VectorXf::Zero(kStateDim);
  w.w_ih = Eigen::MatrixXf::Zero(3 * kGruHidden, kGainIn + (noise_input ? kGainNoiseIn : 0));
  w.w_hh = Eigen::MatrixXf::Zero(3 * kGruHidden, kGruHidden);
  w.b_ih = Eigen::VectorXf::Zero(3 * kGruHidden);
  w.b_hh = Eigen::VectorXf::Zero(3 * kGruHidden);
  w.w_out = Eigen::MatrixXf::Zero(kStateDim, kGruHidden);
  w.b_out = Eigen::VectorXf::Zero(kStateDim);
  return w;
}

bool LearnedKfWeights::ShapesValid() const {
  auto is = [](const Eigen::MatrixXf& m, int r, int c) { return m.rows() == r && m.cols() == c; };
  auto vec = [](const Eigen::VectorXf& v, int n) { return v.size() == n; };
  return is(w1, kResidualHidden, kResidualIn) && vec(b1, kResidualHidden) &&
         is(w2, kResidualHidden, kResidualHidden) && vec(b2, kResidualHidden) &&
         is(w3, kStateDim, kResidualHidden) && vec(b3, kStateDim) &&
         (is(w_ih, 3 * kGruHidden, kGainIn) || is(w_ih, 3 * kGruHidden, kGainIn + kGainNoiseIn)) &&
         is(w_hh, 3 * kGruHidden, kGruHidden) && vec(b_ih, 3 * kGruHidden) &&
         vec(b_hh, 3 * kGruHidden) && is(w_out, kStateDim, kGruHidden) && vec(b_out, kStateDim);
}

LearnedTrackState LearnedTrackState::Start(const State& z) {
  LearnedTrackState t;
  t.posteriors.reserve(kHistory + 1);  // the history's largest size, briefly, before a trim
  t.posteriors.push_back(z);
  t.last_prior = z;
  t.updates = 1;
  t.beta = 1.0 / kBetaRampFrames;
  return t;
}

Eigen::Matrix<float, kResidualIn, 1> ResidualFeatures(const LearnedTrackState& t) {
  State v;
  return ResidualFeatures(t, &v);
}

Eigen::Matrix<float, kResidualIn, 1> ResidualFeatures(const LearnedTrackState& t, State* velocity) {
  Eigen::Matrix<float, kResidualIn, 1> f = Eigen::Matrix<float, kResidualIn, 1>::Zero();
  const auto& p = t.posteriors;
  const int n = static_cast<int>(p.size());
  // Consecutive differences, newest first; missing history gives zeros.
  for (int k = 0; k < 3; ++k) {
    const int a = n - 1 - k, b = n - 2 - k;
    if (b < 0) break;
    const State d = WrapDiff(p[a] - p[b]);
    for (int i = 0; i < kStateDim; ++i)
      f[k * kStateDim + i] = static_cast<float>(d[i] / kFeatureScale[i]);
  }
  const State v = MeanVelocity(t);
  *velocity = v;
  const State c = WrapDiff(t.posterior() - t.last_prior);
  for (int i = 0; i < kStateDim; ++i) {
    f[3 * kStateDim + i] = static_cast<float>(v[i] / kFeatureScale[i]);
    f[4 * kStateDim + i] = static_cast<float>(c[i] / kFeatureScale[i]);
  }
  f[5 * kStateDim] = static_cast<float>(std::min(n, kHistory)) / kHistory;
  return f;
}

Eigen::Matrix<float, kGainIn, 1> GainFeatures(const LearnedTrackState& t, const State& innovation) {
  Eigen::Matrix<float, kGainIn, 1> f;
  const auto& p = t.posteriors;
  const State change = p.size() >= 2 ? WrapDiff(p[p.size() - 1] - p[p.size() - 2]) : State::Zero();
  for (int i = 0; i < kStateDim; ++i) {
    f[i] = static_cast<float>(innovation[i] / kFeatureScale[i]);
    f[kStateDim + i] = static_cast<float>(t.last_innovation[i] / kFeatureScale[i]);
    f[2 * kStateDim + i] = static_cast<float>(change[i] / kFeatureScale[i]);
  }
  return f;
}

Eigen::Matrix<float, kGainNoiseIn, 1> NoiseFeatures(const State& sigma) {
  Eigen::Matrix<float, kGainNoiseIn, 1> f;
  for (int i = 0; i < kStateDim; ++i)
    f[i] = static_cast<float>(std::log(std::max(sigma[i], 1e-4) / kFeatureScale[i]));
  return f;
}

Eigen::MatrixXf ResidualForward(const LearnedKfWeights& w, const Eigen::MatrixXf& x) {
  Eigen::MatrixXf h1 = ((w.w1 * x).colwise() + w.b1).array().tanh().matrix();
  Eigen::MatrixXf h2 = ((w.w2 * h1).colwise() + w.b2).array().tanh().matrix();
  return (w.w3 * h2).colwise() + w.b3;
}

Eigen::MatrixXf GainForward(const LearnedKfWeights& w, const Eigen::MatrixXf& x,
                            Eigen::MatrixXf* hidden) {
  const int H = kGruHidden;
  const Eigen::MatrixXf gi = (w.w_ih * x).colwise() + w.b_ih;
  const Eigen::MatrixXf gh = (w.w_hh * *hidden).colwise() + w.b_hh;
  // The gates for all tracks at once, with Eigen's vectorised logistic and tanh (within a few
  // float ulps of std::exp / std::tanh).
  const Eigen::ArrayXXf r = (gi.topRows(H) + gh.topRows(H)).array().logistic();
  const Eigen::ArrayXXf z = (gi.middleRows(H, H) + gh.middleRows(H, H)).array().logistic();
  const Eigen::ArrayXXf nn = (gi.bottomRows(H).array() + r * gh.bottomRows(H).array()).tanh();
  hidden->array() = (1 - z) * nn + z * hidden->array();
  const Eigen::MatrixXf logits = (w.w_out * *hidden).colwise() + w.b_out;
  Eigen::MatrixXf gains = logits.array().logistic().matrix();
  return gains;
}

namespace {

// PredictBatch with the buffers *ws.
void Predict(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
             std::vector<State>* priors, Buffers* ws) {
  const int n = static_cast<int>(tracks.size());
  priors->resize(n);
  if (n == 0) return;
  MatView x = View(&ws->x, kResidualIn, n);
  std::vector<State>& velocity = ws->velocity;
  velocity.resize(n);
  for (int c = 0; c < n; ++c) x.col(c) = ResidualFeatures(*tracks[c], &velocity[c]);
  MatView dx = View(&ws->out, kStateDim, n);
  ResidualForwardInto(w, x, n, ws, &dx);
  for (int c = 0; c < n; ++c) {
    LearnedTrackState& t = *tracks[c];
    State prior = t.posterior();
    const State& v = velocity[c];  // MeanVelocity(t)
    for (int i = 0; i < kStateDim; ++i) {
      prior[i] += t.beta * (v[i] + dx(i, c) * kFeatureScale[i]);  // Eq. (2)
    }
    prior[kYaw] = WrapAngleAb3dmot(Remainder2Pi(prior[kYaw]));
    t.last_prior = prior;
    (*priors)[c] = prior;
  }
}

// UpdateBatch with the buffers *ws.
void Update(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
            const std::vector<const State*>& measurements, const std::vector<const State*>* sigmas,
            Buffers* ws) {
  CDKF_CHECK(tracks.size() == measurements.size());
  CDKF_CHECK(w.NoiseInput() == (sigmas != nullptr));
  CDKF_CHECK(!sigmas || sigmas->size() == measurements.size());
  std::vector<int>& measured = ws->measured;
  measured.clear();
  for (size_t c = 0; c < tracks.size(); ++c) {
    LearnedTrackState& t = *tracks[c];
    if (measurements[c] == nullptr) {  // missed: the posterior is the prior
      t.posteriors.push_back(t.last_prior);
      t.misses += 1;
      t.beta = std::max(0.1, t.beta * 0.5);
    } else {
      measured.push_back(static_cast<int>(c));
    }
    if (static_cast<int>(t.posteriors.size()) > kHistory) t.posteriors.erase(t.posteriors.begin());
  }
  const int n = static_cast<int>(measured.size());
  if (n == 0) return;
  const int gain_in = kGainIn + (sigmas ? kGainNoiseIn : 0);
  MatView x = View(&ws->gx, gain_in, n);
  MatView hidden = View(&ws->hidden, kGruHidden, n);
  std::vector<State>& innovation = ws->innovation;
  innovation.resize(n);
  for (int j = 0; j < n; ++j) {
    LearnedTrackState& t = *tracks[measured[j]];
    State z = *measurements[measured[j]];
    // Orientation correction: a heading more than 90 degrees off the prior is flipped by pi.
    double dyaw = Remainder2Pi(z[kYaw] - t.last_prior[kYaw]);
    if (std::abs(dyaw) > kPi / 2) z[kYaw] += kPi;
    innovation[j] = WrapDiff(z - t.last_prior);
    x.col(j).head<kGainIn>() = GainFeatures(t, innovation[j]);
    if (sigmas) {
      const State* sigma = (*sigmas)[measured[j]];
      CDKF_CHECK(sigma != nullptr);
      x.col(j).tail<kGainNoiseIn>() = NoiseFeatures(*sigma);
    }
    hidden.col(j) = t.gru;
  }
  MatView g = View(&ws->out, kStateDim, n);
  GainForwardInto(w, x, n, ws, &hidden, &g);
  for (int j = 0; j < n; ++j) {
    LearnedTrackState& t = *tracks[measured[j]];
    State post = t.last_prior;
    for (int i = 0; i < kStateDim; ++i) post[i] += g(i, j) * innovation[j][i];  // Eq. (3)
    post[kYaw] = WrapAngleAb3dmot(Remainder2Pi(post[kYaw]));
    t.posteriors.push_back(post);
    if (static_cast<int>(t.posteriors.size()) > kHistory) t.posteriors.erase(t.posteriors.begin());
    t.gru = hidden.col(j);
    t.last_innovation = innovation[j];
    t.updates += 1;
    t.misses = 0;
    t.beta = std::min(1.0, static_cast<double>(t.updates) / kBetaRampFrames);
  }
}

}  // namespace

void PredictBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                  std::vector<State>* priors) {
  Buffers ws;
  Predict(w, tracks, priors, &ws);
}

void PredictBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                  std::vector<State>* priors, LearnedKfWorkspace* ws) {
  Predict(w, tracks, priors, WorkspaceAccess::Of(ws));
}

void UpdateBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                 const std::vector<const State*>& measurements) {
  Buffers ws;
  Update(w, tracks, measurements, nullptr, &ws);
}

void UpdateBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                 const std::vector<const State*>& measurements, LearnedKfWorkspace* ws) {
  Update(w, tracks, measurements, nullptr, WorkspaceAccess::Of(ws));
}

void UpdateBatch(const LearnedKfWeights& w, std::vector<LearnedTrackState*>& tracks,
                 const std::vector<const State*>& measurements,
                 const std::vector<const State*>* sigmas, LearnedKfWorkspace* ws) {
  Update(w, tracks, measurements, sigmas, WorkspaceAccess::Of(ws));
}

}  // namespace cdkf::filter
