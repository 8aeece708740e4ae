#include "learned_kf_torch.h"

#include <cmath>
#include <numbers>

namespace cdkf::training {

namespace {

using filter::kGainIn;
using filter::kGruHidden;
using filter::kHistory;
using filter::kResidualHidden;
using filter::kResidualIn;
using filter::kStateDim;
using filter::kYaw;

constexpr double kPi = std::numbers::pi;

torch::Tensor Scale() {
  return torch::tensor(
      std::vector<float>(filter::kFeatureScale.begin(), filter::kFeatureScale.end()));
}

// Wraps the yaw column of a [B, 7] difference to (-pi, pi].
torch::Tensor WrapYaw(const torch::Tensor& d) {
  auto yaw = d.select(1, kYaw);
  auto wrapped = torch::atan2(torch::sin(yaw), torch::cos(yaw));
  auto out = d.clone();
  out.select(1, kYaw) = wrapped;
  return out;
}

// |state - truth| per component; the yaw error is taken modulo pi, since a box turned by pi is
// the same box (the evaluation's IoU cannot tell them apart, and detectors flip headings).
torch::Tensor BoxError(const torch::Tensor& state, const torch::Tensor& truth) {
  torch::Tensor d = (state - truth).abs();
  auto yaw = state.select(1, kYaw) - truth.select(1, kYaw);
  d.select(1, kYaw) = torch::atan2(torch::sin(2 * yaw), torch::cos(2 * yaw)).abs() / 2;
  return d;
}

Eigen::MatrixXf ToEigen(const torch::Tensor& t) {
  auto c = t.detach().contiguous().to(torch::kFloat);
  const int rows = static_cast<int>(c.size(0));
  const int cols = c.dim() == 2 ? static_cast<int>(c.size(1)) : 1;
  Eigen::MatrixXf m(rows, cols);
  auto a = c.reshape({rows, cols});
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) m(r, k) = a[r][k].item<float>();
  return m;
}

void Assign(torch::Tensor t, const Eigen::MatrixXf& m) {
  torch::NoGradGuard g;
  auto flat = t.view({-1});
  const int64_t rows = m.rows(), cols = m.cols();
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t c = 0; c < cols; ++c) flat[r * cols + c] = m(r, c);
}

}  // namespace

LearnedKfNetImpl::LearnedKfNetImpl(bool noise) : noise_input(noise) {
  l1 = register_module("l1", torch::nn::Linear(kResidualIn, kResidualHidden));
  l2 = register_module("l2", torch::nn::Linear(kResidualHidden, kResidualHidden));
  l3 = register_module("l3", torch::nn::Linear(kResidualHidden, kStateDim));
  gru = register_module(
      "gru", torch::nn::GRUCell(kGainIn + (noise_input ? filter::kGainNoiseIn : 0), kGruHidden));
  out = register_module("out", torch::nn::Linear(kGruHidden, kStateDim));
  // Start near "no residual, gain one half": the filter begins as a plain smoother.
  torch::NoGradGuard g;
  l3->weight.mul_(0.1);
  l3->bias.zero_();
}

torch::Tensor LearnedKfNetImpl::Residual(const torch::Tensor& f) {
  return l3(torch::tanh(l2(torch::tanh(l1(f)))));
}

WindowBatch MakeWindows(const std::vector<dataset::TrajectorySample>& samples, int length) {
  std::vector<float> truth, meas, measured, sigma;
  int64_t n = 0;
  for (const auto& s : samples) {
    const int len = static_cast<int>(s.truth.size());
    for (int start = 0; start + length <= len; start += std::max(1, length / 2)) {
      for (int t = 0; t < length; ++t) {
        for (int i = 0; i < kStateDim; ++i) {
          truth.push_back(static_cast<float>(s.truth[start + t][i]));
          meas.push_back(static_cast<float>(s.measurement[start + t][i]));
          sigma.push_back(s.sigma.empty() ? 1.0f : static_cast<float>(s.sigma[start + t][i]));
        }
        measured.push_back(t == 0 ? 1.0f : static_cast<float>(s.measured[start + t]));
      }
      ++n;
    }
  }
  WindowBatch b;
  b.truth = torch::from_blob(truth.data(), {n, length, kStateDim}, torch::kFloat).clone();
  b.measurement = torch::from_blob(meas.data(), {n, length, kStateDim}, torch::kFloat).clone();
  b.measured = torch::from_blob(measured.data(), {n, length}, torch::kFloat).clone();
  b.sigma = torch::from_blob(sigma.data(), {n, length, kStateDim}, torch::kFloat).clone();
  return b;
}

torch::Tensor UnrolledLoss(LearnedKfNet& net, const WindowBatch& b, torch::Tensor* prior_mae) {
  const int64_t B = b.truth.size(0), T = b.truth.size(1);
  const torch::Tensor scale = Scale();
  std::vector<torch::Tensor> posts = {b.measurement.select(1, 0)};
  torch::Tensor last_prior = posts[0];
  torch::Tensor last_innov = torch::zeros({B, kStateDim});
  torch::Tensor h = torch::zeros({B, kGruHidden});
  torch::Tensor updates = torch::ones({B});
  torch::Tensor beta = torch::full({B}, 1.0f / filter::kBetaRampFrames);
  torch::Tensor loss = torch::zeros({});
  torch::Tensor mae = torch::zeros({kStateDim});
  for (int64_t t = 1; t < T; ++t) {
    const int64_t n = static_cast<int64_t>(posts.size());
    // Residual features: three consecutive posterior differences (newest first), the last
    // correction, the history fill.
    std::vector<torch::Tensor> parts;
    for (int k = 0; k < 3; ++k) {
      const int64_t a = n - 1 - k, c = n - 2 - k;
      parts.push_back(c < 0 ? torch::zeros({B, kStateDim}) : WrapYaw(posts[a] - posts[c]) / scale);
    }
    const torch::Tensor v = n >= 2
                                ? WrapYaw(posts.back() - posts.front()) / static_cast<double>(n - 1)
                                : torch::zeros({B, kStateDim});
    parts.push_back(v / scale);
    parts.push_back(WrapYaw(posts.back() - last_prior) / scale);
    parts.push_back(
        torch::full({B, 1}, static_cast<float>(std::min<int64_t>(n, kHistory)) / kHistory));
    const torch::Tensor dx = net->Residual(torch::cat(parts, 1));
    torch::Tensor prior = posts.back() + beta.unsqueeze(1) * (v + dx * scale);  // Eq. (2)
    prior = WrapYaw(prior);
    // Orientation correction of the measurement, then the innovation.
    torch::Tensor z = b.measurement.select(1, t).clone();
    {
      auto dyaw = z.select(1, kYaw) - prior.select(1, kYaw);
      dyaw = torch::atan2(torch::sin(dyaw), torch::cos(dyaw));
      auto flip = (dyaw.abs() > kPi / 2).to(torch::kFloat);
      z.select(1, kYaw) = z.select(1, kYaw) + flip * static_cast<float>(kPi);
    }
    const torch::Tensor innov = WrapYaw(z - prior);
    const torch::Tensor change =
        n >= 2 ? WrapYaw(posts[n - 1] - posts[n - 2]) : torch::zeros({B, kStateDim});
    std::vector<torch::Tensor> gain_parts = {innov / scale, last_innov / scale, change / scale};
    if (net->noise_input)  // filter::NoiseFeatures
      gain_parts.push_back(torch::log(torch::clamp(b.sigma.select(1, t), 1e-4) / scale));
    const torch::Tensor gf = torch::cat(gain_parts, 1);
    const torch::Tensor h_new = net->gru(gf, h);
    const torch::Tensor g = torch::sigmoid(net->out(h_new));
    const torch::Tensor post_meas = WrapYaw(prior + g * innov);  // Eq. (3)
    const torch::Tensor m = b.measured.select(1, t).unsqueeze(1);
    const torch::Tensor post = m * post_meas + (1 - m) * prior;
    h = m * h_new + (1 - m) * h;
    last_innov = m * innov + (1 - m) * last_innov;
    const torch::Tensor ms = m.squeeze(1);
    updates = updates + ms;
    beta = ms * torch::clamp(updates / filter::kBetaRampFrames, 0.0, 1.0) +
           (1 - ms) * torch::clamp(beta * 0.5, 0.1, 1.0);
    last_prior = prior;
    posts.push_back(post);
    if (static_cast<int64_t>(posts.size()) > kHistory) posts.erase(posts.begin());
    const torch::Tensor truth = b.truth.select(1, t);
    const torch::Tensor e_prior = BoxError(prior, truth);
    const torch::Tensor e_post = BoxError(post, truth);
    loss = loss + e_prior.sum(1).mean() + e_post.sum(1).mean();
    mae = mae + e_prior.mean(0).detach();
  }
  if (prior_mae) *prior_mae = mae / static_cast<double>(T - 1);
  return loss / static_cast<double>(T - 1);
}

filter::LearnedKfWeights ToWeights(LearnedKfNet& net) {
  filter::LearnedKfWeights w;
  w.w1 = ToEigen(net->l1->weight);
  w.b1 = ToEigen(net->l1->bias);
  w.w2 = ToEigen(net->l2->weight);
  w.b2 = ToEigen(net->l2->bias);
  w.w3 = ToEigen(net->l3->weight);
  w.b3 = ToEigen(net->l3->bias);
  w.w_ih = ToEigen(net->gru->weight_ih);
  w.w_hh = ToEigen(net->gru->weight_hh);
  w.b_ih = ToEigen(net->gru->bias_ih);
  w.b_hh = ToEigen(net->gru->bias_hh);
  w.w_out = ToEigen(net->out->weight);
  w.b_out = ToEigen(net->out->bias);
  return w;
}

void FromWeights(const filter::LearnedKfWeights& w, LearnedKfNet& net) {
  Assign(net->l1->weight, w.w1);
  Assign(net->l1->bias, w.b1);
  Assign(net->l2->weight, w.w2);
  Assign(net->l2->bias, w.b2);
  Assign(net->l3->weight, w.w3);
  Assign(net->l3->bias, w.b3);
  Assign(net->gru->weight_ih, w.w_ih);
  Assign(net->gru->weight_hh, w.w_hh);
  Assign(net->gru->bias_ih, w.b_ih);
  Assign(net->gru->bias_hh, w.b_hh);
  Assign(net->out->weight, w.w_out);
  Assign(net->out->bias, w.b_out);
}

}  // namespace cdkf::training
