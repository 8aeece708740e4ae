// The learned filter in libtorch, for training: the same networks and the same unrolled filter
// as core/filter/learned_kf (which runs them in Eigen), batched over trajectory windows.
// Only the optional training target links libtorch.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "cdkf/dataset/learned_kf_io.h"
#include "cdkf/filter/learned_kf.h"

namespace cdkf::training {

struct LearnedKfNetImpl : torch::nn::Module {
  // noise_input: the gain GRU also takes the measurement's error-model sigma
  // (filter::NoiseFeatures), kGainIn + kGainNoiseIn inputs.
  explicit LearnedKfNetImpl(bool noise_input = false);
  bool noise_input = false;
  torch::Tensor Residual(const torch::Tensor& features);  // [B, kResidualIn] -> [B, 7]
  torch::nn::Linear l1{nullptr}, l2{nullptr}, l3{nullptr};
  torch::nn::GRUCell gru{nullptr};
  torch::nn::Linear out{nullptr};
};
TORCH_MODULE(LearnedKfNet);

// A batch of windows: truth, measurement, sigma [B, T, 7], measured [B, T] (float 0/1). sigma is
// the measurements' error-model sigma (ones when the samples carry none).
struct WindowBatch {
  torch::Tensor truth, measurement, measured, sigma;
};

// Cuts trajectories into windows of `length` frames (stride length / 2).
WindowBatch MakeWindows(const std::vector<dataset::TrajectorySample>& samples, int length);

// Runs the filter over the windows; returns the mean L1 loss of priors and posteriors (summed
// over the 7 components; yaw modulo pi) and, if given, the per-component mean absolute errors of
// the priors [7] (one-step prediction errors).
torch::Tensor UnrolledLoss(LearnedKfNet& net, const WindowBatch& b,
                           torch::Tensor* prior_mae = nullptr);

// Conversions between the torch module and the plain weights struct.
filter::LearnedKfWeights ToWeights(LearnedKfNet& net);
void FromWeights(const filter::LearnedKfWeights& w, LearnedKfNet& net);

}  // namespace cdkf::training
