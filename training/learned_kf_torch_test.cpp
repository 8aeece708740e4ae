// The Eigen forward pass of the learned filter equals libtorch's on the same weights, and a few
// training steps lower the loss. Built only where libtorch is installed.
#include "learned_kf_torch.h"

#include <gtest/gtest.h>

#include "cdkf/filter/learned_kf.h"

namespace cdkf::training {
namespace {

void ExpectEigenEqualsLibtorch(bool noise_input) {
  torch::manual_seed(3);
  LearnedKfNet net(noise_input);
  // Random non-trivial weights everywhere (the constructor shrinks the last layer).
  {
    torch::NoGradGuard g;
    for (auto& p : net->parameters()) p.uniform_(-0.5, 0.5);
  }
  const filter::LearnedKfWeights w = ToWeights(net);
  ASSERT_TRUE(w.ShapesValid());
  const int n = 9;
  torch::Tensor xr = torch::randn({n, filter::kResidualIn});
  const int gain_in = filter::kGainIn + (noise_input ? filter::kGainNoiseIn : 0);
  ASSERT_EQ(w.NoiseInput(), noise_input);
  torch::Tensor xg = torch::randn({n, gain_in});
  torch::Tensor h0 = torch::randn({n, filter::kGruHidden});
  torch::NoGradGuard g;
  const torch::Tensor r_torch = net->Residual(xr);
  const torch::Tensor h_torch = net->gru(xg, h0);
  const torch::Tensor g_torch = torch::sigmoid(net->out(h_torch));
  Eigen::MatrixXf er(filter::kResidualIn, n), eg(gain_in, n), eh(filter::kGruHidden, n);
  for (int c = 0; c < n; ++c) {
    for (int i = 0; i < filter::kResidualIn; ++i) er(i, c) = xr[c][i].item<float>();
    for (int i = 0; i < gain_in; ++i) eg(i, c) = xg[c][i].item<float>();
    for (int i = 0; i < filter::kGruHidden; ++i) eh(i, c) = h0[c][i].item<float>();
  }
  const Eigen::MatrixXf r_eigen = filter::ResidualForward(w, er);
  const Eigen::MatrixXf g_eigen = filter::GainForward(w, eg, &eh);
  for (int c = 0; c < n; ++c) {
    for (int i = 0; i < filter::kStateDim; ++i) {
      EXPECT_NEAR(r_eigen(i, c), r_torch[c][i].item<float>(), 1e-5) << "residual " << i << "," << c;
      EXPECT_NEAR(g_eigen(i, c), g_torch[c][i].item<float>(), 1e-5) << "gain " << i << "," << c;
    }
    for (int i = 0; i < filter::kGruHidden; ++i)
      EXPECT_NEAR(eh(i, c), h_torch[c][i].item<float>(), 1e-5) << "hidden " << i << "," << c;
  }
  // And the weights survive the conversion back.
  LearnedKfNet copy(noise_input);
  FromWeights(w, copy);
  EXPECT_TRUE(torch::allclose(copy->Residual(xr), r_torch));
}

TEST(LearnedKfTorchTest, EigenResidualAndGainEqualLibtorch) { ExpectEigenEqualsLibtorch(false); }

TEST(LearnedKfTorchTest, TheNoiseAwareGainEqualsLibtorch) { ExpectEigenEqualsLibtorch(true); }

TEST(LearnedKfTorchTest, AFewTrainingStepsLowerTheLoss) {
  torch::manual_seed(5);
  // Constant-velocity trajectories with noisy measurements.
  std::vector<dataset::TrajectorySample> samples;
  for (int k = 0; k < 64; ++k) {
    dataset::TrajectorySample s;
    const double vx = 0.3 + 0.02 * k, vz = -0.1 + 0.005 * k;
    for (int t = 0; t < 20; ++t) {
      filter::State x;
      x << 5 + vx * t, -1.0, 3 + vz * t, 0.2, 4.5, 1.9, 1.6;
      s.truth.push_back(x);
      filter::State z = x;
      z[0] += 0.2 * std::sin(1.7 * t + k);
      z[2] += 0.2 * std::cos(2.3 * t + k);
      s.measurement.push_back(z);
      s.measured.push_back(1);
    }
    samples.push_back(s);
  }
  const WindowBatch b = MakeWindows(samples, 20);
  LearnedKfNet net;
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  double first = 0, last = 0;
  for (int step = 0; step < 30; ++step) {
    opt.zero_grad();
    torch::Tensor loss = UnrolledLoss(net, b);
    if (step == 0) first = loss.item<double>();
    last = loss.item<double>();
    loss.backward();
    opt.step();
  }
  EXPECT_LT(last, 0.9 * first) << "first " << first << " last " << last;
}

}  // namespace
}  // namespace cdkf::training
