// cdkf-train: trains the learned Kalman filter on V2V4Real ground-truth trajectories with real
// detection residuals as measurement noise, and writes the weights file the tracker loads.
//
//   cdkf-train --data ../shared/data/v2v4real/train --out models/learned_kf.bin --seed 1
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>

#include "cdkf/dataset/error_model_io.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/learned_kf_io.h"
#include "cdkf/dataset/rng.h"
#include "cdkf/tracker/ab3dmot.h"
#include "learned_kf_torch.h"

using namespace cdkf;

namespace {

// One-step prediction errors (prior vs truth) over trajectories: mean |dx|, |dz|, BEV distance
// and |dyaw| modulo pi, for the learned filter (Eigen inference) and AB3DMOT's constant-velocity
// Kalman filter on the same measurements.
struct OneStep {
  double x = 0, z = 0, bev = 0, yaw = 0;
  int64_t n = 0;
  void Add(const filter::State& prior, const filter::State& truth) {
    const double dx = prior[0] - truth[0], dz = prior[2] - truth[2];
    double dyaw = std::remainder(prior[3] - truth[3], M_PI);
    x += std::abs(dx);
    z += std::abs(dz);
    bev += std::hypot(dx, dz);
    yaw += std::abs(dyaw);
    ++n;
  }
  void Print(const char* name) const {
    std::printf("| %s | %.3f | %.3f | %.3f | %.4f |\n", name, x / n, z / n, bev / n, yaw / n);
  }
};

void CompareOneStep(const filter::LearnedKfWeights& w,
                    const std::vector<dataset::TrajectorySample>& samples) {
  OneStep learned, cv;
  const tracker::Ab3dmotParams kf = tracker::Ab3dmotPreset();
  using Mat = Eigen::Matrix<double, 10, 10>;
  Mat f = Mat::Identity();
  f(0, 7) = f(1, 8) = f(2, 9) = 1;
  Mat q = Mat::Identity() * kf.q_box;
  q.block<3, 3>(7, 7) = Eigen::Matrix3d::Identity() * kf.q_velocity;
  Eigen::Matrix<double, 7, 10> h = Eigen::Matrix<double, 7, 10>::Zero();
  h.leftCols<7>().setIdentity();
  filter::LearnedKfWorkspace ws;
  for (const auto& s : samples) {
    // Learned filter, one track.
    filter::LearnedTrackState t = filter::LearnedTrackState::Start(s.measurement[0]);
    // CV Kalman filter with AB3DMOT's P0, Q, R = I and orientation correction.
    Eigen::Matrix<double, 10, 1> x = Eigen::Matrix<double, 10, 1>::Zero();
    x.head<7>() = s.measurement[0];
    Mat p = Mat::Identity() * kf.p0_box;
    p.block<3, 3>(7, 7) = Eigen::Matrix3d::Identity() * kf.p0_velocity;
    for (size_t k = 1; k < s.truth.size(); ++k) {
      std::vector<filter::LearnedTrackState*> ts = {&t};
      std::vector<filter::State> priors;
      filter::PredictBatch(w, ts, &priors);
      learned.Add(priors[0], s.truth[k]);
      x = f * x;
      p = f * p * f.transpose() + q;
      cv.Add(x.head<7>(), s.truth[k]);
      const filter::State* z = s.measured[k] ? &s.measurement[k] : nullptr;
      const std::vector<const filter::State*> sigma = {z && w.NoiseInput() ? &s.sigma[k] : nullptr};
      filter::UpdateBatch(w, ts, {z}, w.NoiseInput() ? &sigma : nullptr, &ws);
      if (z) {
        filter::State zz = *z;
        if (std::abs(std::remainder(zz[3] - x[3], 2 * M_PI)) > M_PI / 2) zz[3] += M_PI;
        filter::State y = zz - h * x;
        y[3] = std::remainder(y[3], 2 * M_PI);
        const Eigen::Matrix<double, 7, 7> sm =
            h * p * h.transpose() + Eigen::Matrix<double, 7, 7>::Identity() * kf.r;
        const Eigen::Matrix<double, 10, 7> kg = sm.ldlt().solve(h * p).transpose();
        x += kg * y;
        const Mat ikh = Mat::Identity() - kg * h;
        p = ikh * p * ikh.transpose() + kg * kf.r * kg.transpose();
      }
    }
  }
  std::printf("one-step prediction error on the validation trajectories (%lld steps):\n",
              static_cast<long long>(cv.n));
  std::printf("| filter | x [m] | z [m] | BEV [m] | yaw mod pi [rad] |\n|---|---|---|---|---|\n");
  cv.Print("constant-velocity KF (AB3DMOT)");
  learned.Print("learned (this model)");
}

// cdkf-train's options (the shipped model's settings by default).
struct TrainArgs {
  std::string data, out;
  uint64_t seed = 1;
  int epochs = 150, window = 40, threads = 2, batch = 128;
  std::string first_val = "0026";
  double miss_rate = 0.05;
  std::string error_model;
  std::vector<std::string> only_train, only_val;
  std::string evaluate;
};

void Register(CLI::App& app, TrainArgs& a) {
  app.add_option("--data", a.data, "Training split in the V2V4Real layout")
      ->required()
      ->check(CLI::ExistingDirectory);
  app.add_option("--out", a.out, "Weights file to write")->required();
  app.add_option("--seed", a.seed, "Random seed");
  app.add_option("--epochs", a.epochs, "Epochs")->check(CLI::Range(1, 1000));
  app.add_option("--window", a.window, "Frames per training window")->check(CLI::Range(5, 200));
  app.add_option("--batch", a.batch, "Batch size")->check(CLI::Range(1, 4096));
  app.add_option("--threads", a.threads, "Torch threads")->check(CLI::Range(1, 16));
  app.add_option("--first-val", a.first_val,
                 "Sequences from this name on are held out for validation");
  app.add_option("--miss-rate", a.miss_rate, "Share of frames dropped to train missed detections")
      ->check(CLI::Range(0.0, 0.9));
  app.add_option("--error-model", a.error_model,
                 "Train the noise-aware gain: each measurement's sigma from this detection error "
                 "model (builtin or a path; models/learned_kf_noise.bin)");
  app.add_option("--train-sequences", a.only_train,
                 "Train on these sequences only (comma-separated names; with --val-sequences, "
                 "instead of --first-val: what cdkf cv gives for a fold's training part)")
      ->delimiter(',');
  app.add_option("--val-sequences", a.only_val,
                 "Choose the epoch on these sequences (comma-separated; with --train-sequences)")
      ->delimiter(',');
  app.add_option("--evaluate", a.evaluate,
                 "Only compare this weights file with the constant-velocity filter on the "
                 "validation sequences (no training)");
}

// The training and validation sequences: --train-sequences / --val-sequences as given (each in
// the seqmap, none in both), else the seqmap split at --first-val. An error names the option.
Status SplitSequences(const TrainArgs& a, const std::vector<dataset::SeqmapEntry>& seqmap,
                      std::vector<std::string>* train, std::vector<std::string>* val) {
  if (a.only_train.empty() != a.only_val.empty()) {
    return Status::InvalidArgument("--train-sequences and --val-sequences go together");
  }
  if (a.only_train.empty()) {
    for (const auto& e : seqmap) (e.name < a.first_val ? *train : *val).push_back(e.name);
    return Status::Ok();
  }
  for (const std::vector<std::string>* list : {&a.only_train, &a.only_val}) {
    for (const std::string& name : *list) {
      if (std::none_of(seqmap.begin(), seqmap.end(),
                       [&](const dataset::SeqmapEntry& e) { return e.name == name; })) {
        return Status::InvalidArgument("sequence '" + name + "' is not in " + a.data +
                                       "/seqmap.txt");
      }
      if (list == &a.only_val &&
          std::find(a.only_train.begin(), a.only_train.end(), name) != a.only_train.end()) {
        return Status::InvalidArgument("sequence '" + name +
                                       "' is in both --train-sequences and --val-sequences");
      }
    }
  }
  *train = a.only_train;
  *val = a.only_val;
  return Status::Ok();
}

// --error-model: none (empty), the builtin model, or a file.
Result<std::optional<DetectionErrorModel>> LoadErrorModel(const std::string& spec) {
  if (spec.empty()) return std::optional<DetectionErrorModel>();
  auto m = spec == "builtin" ? dataset::BuiltinErrorModel() : dataset::ReadErrorModel(spec);
  if (!m.ok()) return Status::InvalidArgument("--error-model: " + m.status().message());
  return std::optional<DetectionErrorModel>(std::move(*m));
}

// The validation trajectories cut into windows of `window` frames, half a window apart (what
// the loss sees), each starting with a measurement.
std::vector<dataset::TrajectorySample> ValidationWindows(
    const std::vector<dataset::TrajectorySample>& val, int window) {
  std::vector<dataset::TrajectorySample> windows;
  for (const auto& v : val) {
    for (size_t start = 0; start + window <= v.truth.size(); start += std::max(1, window / 2)) {
      dataset::TrajectorySample c;
      c.truth.assign(v.truth.begin() + start, v.truth.begin() + start + window);
      c.measurement.assign(v.measurement.begin() + start, v.measurement.begin() + start + window);
      c.measured.assign(v.measured.begin() + start, v.measured.begin() + start + window);
      if (!v.sigma.empty()) {
        c.sigma.assign(v.sigma.begin() + start, v.sigma.begin() + start + window);
      }
      c.measured[0] = 1;
      windows.push_back(c);
    }
  }
  return windows;
}

// --evaluate: the weights file against the constant-velocity filter on the validation
// trajectories and on their windows; 2 when the file does not fit --error-model.
int Evaluate(const TrainArgs& a, const std::vector<dataset::TrajectorySample>& val,
             const DetectionErrorModel* sigma_model) {
  auto w = dataset::ReadLearnedKf(a.evaluate);
  if (!w.ok()) {
    std::cerr << "cdkf-train: " << w.status().message() << "\n";
    return 2;
  }
  if (w->NoiseInput() != (sigma_model != nullptr)) {
    std::cerr << "cdkf-train: " << a.evaluate
              << (sigma_model
                      ? ": its gain does not take the measurement noise; leave out --error-model\n"
                      : ": its gain takes the measurement noise: give --error-model\n");
    return 2;
  }
  CompareOneStep(*w, val);
  // The same on the training windows' cut of the validation set (what the loss sees).
  std::printf("on validation windows of %d frames:\n", a.window);
  CompareOneStep(*w, ValidationWindows(val, a.window));
  return 0;
}

// Prints how many trajectories and windows each part has, and its sequences by name, so that a
// log shows what the model saw (cdkf cv's tests read it).
void PrintParts(const std::vector<std::string>& train_seqs,
                const std::vector<std::string>& val_seqs, size_t train_trajectories,
                size_t val_trajectories, const dataset::TrainingDataStats& st_train,
                const training::WindowBatch& all, const training::WindowBatch& val_b) {
  std::printf(
      "train: %zu sequences, %zu trajectories, %lld boxes (%lld with a real detection), %lld "
      "windows\n",
      train_seqs.size(), train_trajectories, static_cast<long long>(st_train.boxes),
      static_cast<long long>(st_train.matched), static_cast<long long>(all.truth.size(0)));
  std::printf("val:   %zu sequences, %zu trajectories, %lld windows\n", val_seqs.size(),
              val_trajectories, static_cast<long long>(val_b.truth.size(0)));
  for (const auto* part : {&train_seqs, &val_seqs}) {
    std::string names;
    for (const std::string& n : *part) names += (names.empty() ? "" : " ") + n;
    std::printf("%s sequences: %s\n", part == &train_seqs ? "train" : "val", names.c_str());
  }
}

// One epoch of Adam over the training windows in a random order; the mean loss of its batches.
double TrainEpoch(const TrainArgs& a, training::LearnedKfNet& net, torch::optim::Adam& opt,
                  const training::WindowBatch& all, dataset::Rng& rng) {
  const int64_t n = all.truth.size(0);
  std::vector<int64_t> order(n);
  for (int64_t i = 0; i < n; ++i) order[i] = i;
  for (int64_t i = n - 1; i > 0; --i) {
    std::swap(order[i], order[rng.UniformInt(static_cast<uint64_t>(i + 1))]);
  }
  const torch::Tensor perm = torch::tensor(order);
  double train_loss = 0;
  int batches = 0;
  net->train();
  for (int64_t s = 0; s < n; s += a.batch) {
    const torch::Tensor idx = perm.slice(0, s, std::min(n, s + a.batch));
    training::WindowBatch b{all.truth.index_select(0, idx), all.measurement.index_select(0, idx),
                            all.measured.index_select(0, idx), all.sigma.index_select(0, idx)};
    opt.zero_grad();
    torch::Tensor loss = training::UnrolledLoss(net, b);
    loss.backward();
    torch::nn::utils::clip_grad_norm_(net->parameters(), 5.0);
    opt.step();
    train_loss += loss.item<double>();
    ++batches;
  }
  return train_loss / batches;
}

// --epochs epochs; the weights of the epoch with the smallest validation loss, and that loss in
// *best_val.
filter::LearnedKfWeights Train(const TrainArgs& a, bool noise_input,
                               const training::WindowBatch& all, const training::WindowBatch& val_b,
                               double* best_val) {
  training::LearnedKfNet net(noise_input);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3).weight_decay(1e-5));
  dataset::Rng rng(a.seed);
  *best_val = 1e18;
  filter::LearnedKfWeights best;
  const auto t0 = std::chrono::steady_clock::now();
  for (int epoch = 1; epoch <= a.epochs; ++epoch) {
    const double train_loss = TrainEpoch(a, net, opt, all, rng);
    torch::NoGradGuard ng;
    net->eval();
    torch::Tensor mae;
    const double val_loss = training::UnrolledLoss(net, val_b, &mae).item<double>();
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "epoch %3d/%d  train loss %.4f  val loss %.4f  val one-step |err| x %.3f y %.3f z %.3f "
        "yaw %.4f  (%.0f s)\n",
        epoch, a.epochs, train_loss, val_loss, mae[0].item<double>(), mae[1].item<double>(),
        mae[2].item<double>(), mae[3].item<double>(), secs);
    std::fflush(stdout);
    if (val_loss < *best_val) {
      *best_val = val_loss;
      best = training::ToWeights(net);
    }
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cdkf-train: train the CDKF-Track learned Kalman filter (libtorch)"};
  TrainArgs a;
  Register(app, a);
  CLI11_PARSE(app, argc, argv);

  torch::manual_seed(a.seed);
  torch::set_num_threads(a.threads);
  auto seqmap = dataset::ReadSeqmap(a.data + "/seqmap.txt");
  if (!seqmap.ok()) {
    std::cerr << "cdkf-train: " << seqmap.status().message() << "\n";
    return 2;
  }
  std::vector<std::string> train_seqs, val_seqs;
  if (Status s = SplitSequences(a, *seqmap, &train_seqs, &val_seqs); !s.ok()) {
    std::cerr << "cdkf-train: " << s.message() << "\n";
    return 2;
  }
  Result<std::optional<DetectionErrorModel>> model = LoadErrorModel(a.error_model);
  if (!model.ok()) {
    std::cerr << "cdkf-train: " << model.status().message() << "\n";
    return 2;
  }
  const DetectionErrorModel* sigma_model = *model ? &**model : nullptr;
  dataset::TrainingDataStats st_train, st_val;
  auto train = dataset::BuildTrajectorySamples(a.data, train_seqs, a.seed, a.miss_rate, &st_train,
                                               sigma_model);
  auto val = dataset::BuildTrajectorySamples(a.data, val_seqs, a.seed + 1, a.miss_rate, &st_val,
                                             sigma_model);
  if (!train.ok() || !val.ok()) {
    std::cerr << "cdkf-train: " << (train.ok() ? val.status() : train.status()).message() << "\n";
    return 2;
  }
  if (!a.evaluate.empty()) return Evaluate(a, *val, sigma_model);
  const training::WindowBatch all = training::MakeWindows(*train, a.window);
  const training::WindowBatch val_b = training::MakeWindows(*val, a.window);
  PrintParts(train_seqs, val_seqs, train->size(), val->size(), st_train, all, val_b);
  double best_val = 0;
  const filter::LearnedKfWeights best = Train(a, sigma_model != nullptr, all, val_b, &best_val);
  if (Status s = dataset::WriteLearnedKf(a.out, best); !s.ok()) {
    std::cerr << "cdkf-train: " << s.message() << "\n";
    return 2;
  }
  std::printf("best val loss %.4f -> %s\n", best_val, a.out.c_str());
  CompareOneStep(best, *val);
  return 0;
}
