// The kernels of one CDKF-Track frame, each on its own: the box affinities (3D IoU, GIoU, CIoU),
// the assignment solvers (SciPy's shortest augmenting path and the evaluator's Munkres), the
// graph-Laplacian refinement, DBSCAN, the Haar refinement of track windows and one batched step
// of the learned filter.
//
// Inputs are seeded and synthetic. "Frame" inputs place cars at a constant density (one car per
// kAreaPerCar m^2 on a jittered grid, so no two cars overlap) with AB3DMOT's box axes: the ground
// plane is (x, z), y is the height (the V2V4Real files' LiDAR height, about -1.2 m). Scaling rows
// set the complexity N, so the JSON output carries Google Benchmark's fitted complexity.
//
//   build/bin/cdkf_bench --benchmark_filter='Iou|Ciou|Assignment|Munkres|Laplacian|Dbscan|Haar|Kf'
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/assoc/munkres.h"
#include "cdkf/cluster/dbscan.h"
#include "cdkf/dataset/config.h"
#include "cdkf/dataset/learned_kf_io.h"
#include "cdkf/filter/learned_kf.h"
#include "cdkf/fusion/graph_laplacian.h"
#include "cdkf/geometry/ciou.h"
#include "cdkf/geometry/iou.h"
#include "cdkf/smoothing/haar_wavelet.h"

namespace cdkf {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kAreaPerCar = 100.0;  // [m^2] density of the "frame" inputs (a dense car park)

// Boxes scattered in a 6 m cube: most pairs overlap (the polygon clip always runs).
std::vector<Box3D> RandomBoxes(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(-3, 3), size(1.5, 5), yaw(-3.1, 3.1);
  std::vector<Box3D> boxes;
  for (int i = 0; i < n; ++i)
    boxes.push_back(
        Box3D{pos(rng), -1 + 0.2 * pos(rng), pos(rng), size(rng), size(rng) / 2, 1.5, yaw(rng)});
  return boxes;
}

// n cars at one car per `area_per_car` m^2: a jittered grid of square cells, n of them chosen at
// random, each car within the middle 40% of its cell (so neighbours never overlap).
std::vector<Box3D> SceneCars(int n, double area_per_car, std::mt19937& rng) {
  const double cell = std::sqrt(area_per_car);  // [m]
  const int k = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  std::vector<int> cells(static_cast<size_t>(k) * k);
  for (size_t i = 0; i < cells.size(); ++i) cells[i] = static_cast<int>(i);
  std::shuffle(cells.begin(), cells.end(), rng);
  std::uniform_real_distribution<double> jitter(-0.3 * cell, 0.3 * cell), yaw(-kPi, kPi);
  std::normal_distribution<double> length(4.5, 0.3), width(1.9, 0.1), height(1.6, 0.1),
      top(-1.2, 0.2);
  std::vector<Box3D> cars;
  for (int i = 0; i < n; ++i) {
    const int c = cells[static_cast<size_t>(i)];
    cars.push_back(Box3D{(c % k + 0.5) * cell + jitter(rng), top(rng),
                         (c / k + 0.5) * cell + jitter(rng), length(rng), width(rng), height(rng),
                         yaw(rng)});
  }
  return cars;
}

// Noisy detections of the same boxes (same order).
std::vector<Box3D> Observe(const std::vector<Box3D>& boxes, double sigma_m, std::mt19937& rng) {
  std::normal_distribution<double> pos(0, sigma_m), yaw(0, 0.05), size(0, 0.05);
  std::vector<Box3D> out;
  for (const Box3D& b : boxes) {
    out.push_back(Box3D{b.x + pos(rng), b.y + 0.3 * pos(rng), b.z + pos(rng), b.l + size(rng),
                        b.w + size(rng), b.h + size(rng), b.yaw + yaw(rng)});
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Box affinities. Arg 0: random boxes in a 6 m cube (as before); 1: a car and a detection of it
// (overlapping, IoU ~0.6); 2: all pairs of a 100-car frame (99% apart, the early-out path).

struct PairSet {
  std::vector<Box3D> a, b;
  const char* label;
};

PairSet MakePairs(int kind) {
  std::mt19937 rng(7);
  PairSet s;
  if (kind == 0) {
    s.a = RandomBoxes(256, 1);
    s.b = RandomBoxes(256, 2);
    s.label = "random boxes in a 6 m cube";
  } else if (kind == 1) {
    s.a = SceneCars(256, kAreaPerCar, rng);
    s.b = Observe(s.a, 0.2, rng);
    s.label = "car vs its detection";
  } else {
    const std::vector<Box3D> cars = SceneCars(100, kAreaPerCar, rng);
    std::vector<Box3D> dets = Observe(cars, 0.2, rng);
    for (const Box3D& x : cars)
      for (const Box3D& y : dets) {
        s.a.push_back(x);
        s.b.push_back(y);
      }
    s.label = "all pairs of a 100-car frame";
  }
  return s;
}

template <double (*Fn)(const Box3D&, const Box3D&)>
void BM_Affinity(benchmark::State& state) {
  const PairSet s = MakePairs(static_cast<int>(state.range(0)));
  const size_t n = s.a.size();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Fn(s.a[i], s.b[i]));
    if (++i == n) i = 0;
  }
  state.SetLabel(s.label);
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));  // pairs
}
void BM_Iou3d(benchmark::State& state) { BM_Affinity<Iou3d>(state); }
void BM_Giou3d(benchmark::State& state) { BM_Affinity<Giou3d>(state); }
void BM_Ciou3d(benchmark::State& state) { BM_Affinity<Ciou3d>(state); }
void BM_IouBev(benchmark::State& state) { BM_Affinity<IouBev>(state); }
BENCHMARK(BM_Iou3d)->DenseRange(0, 2);
BENCHMARK(BM_Giou3d)->DenseRange(0, 2);
BENCHMARK(BM_Ciou3d)->DenseRange(0, 2);
BENCHMARK(BM_IouBev)->DenseRange(0, 2);

// ---------------------------------------------------------------------------------------------
// Assignment. Costs of size n x n: dense uniform random, or a tracking frame (n tracks, n noisy
// detections of them at one car per kAreaPerCar m^2) with cost -CIoU (the pipeline's) or
// 1 - IoU (almost every entry is exactly 1: the sparse structure a gated solver would exploit).

enum CostKind { kDenseRandom = 0, kFrameCiou = 1, kFrameIou = 2 };

Eigen::MatrixXd MakeCost(int n, int kind, unsigned seed) {
  std::mt19937 rng(seed);
  Eigen::MatrixXd c(n, n);
  if (kind == kDenseRandom) {
    std::uniform_real_distribution<double> u(0, 1);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) c(i, j) = u(rng);
    return c;
  }
  const std::vector<Box3D> tracks = SceneCars(n, kAreaPerCar, rng);
  std::vector<Box3D> dets = Observe(tracks, 0.2, rng);
  std::shuffle(dets.begin(), dets.end(), rng);  // a detector's order is not the tracks' order
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      c(i, j) = kind == kFrameCiou ? -Ciou3d(dets[i], tracks[j]) : 1.0 - Iou3d(dets[i], tracks[j]);
  return c;
}

const char* CostLabel(int kind) {
  return kind == kDenseRandom ? "dense uniform costs"
         : kind == kFrameCiou ? "frame, cost -CIoU"
                              : "frame, cost 1-IoU";
}

// SciPy's shortest augmenting path (the tracker's solver).
void BM_LinearSumAssignment(benchmark::State& state, int kind) {
  const int n = static_cast<int>(state.range(0));
  const Eigen::MatrixXd c = MakeCost(n, kind, 5);
  for (auto _ : state) benchmark::DoNotOptimize(LinearSumAssignment(c));
  state.SetLabel(CostLabel(kind));
  state.SetComplexityN(n);
}
// munkres.py's algorithm (the evaluator's solver), on the same matrices: the slower baseline.
void BM_Munkres(benchmark::State& state, int kind) {
  const int n = static_cast<int>(state.range(0));
  const Eigen::MatrixXd c = MakeCost(n, kind, 5);
  std::vector<std::vector<double>> rows(n, std::vector<double>(n));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) rows[i][j] = c(i, j);
  for (auto _ : state) benchmark::DoNotOptimize(MunkresAssignment(rows));
  state.SetLabel(CostLabel(kind));
  state.SetComplexityN(n);
}
BENCHMARK_CAPTURE(BM_LinearSumAssignment, Dense, kDenseRandom)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(500)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);
BENCHMARK_CAPTURE(BM_LinearSumAssignment, FrameCiou, kFrameCiou)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(500)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);
BENCHMARK_CAPTURE(BM_LinearSumAssignment, FrameIou, kFrameIou)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(500)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);
BENCHMARK_CAPTURE(BM_Munkres, Dense, kDenseRandom)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(128)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);
BENCHMARK_CAPTURE(BM_Munkres, FrameCiou, kFrameCiou)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(128)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);

// The n x n -CIoU cost matrix of a frame, the step before the solver in every association.
void BM_CiouCostMatrix(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::mt19937 rng(11);
  const std::vector<Box3D> tracks = SceneCars(n, kAreaPerCar, rng);
  const std::vector<Box3D> dets = Observe(tracks, 0.2, rng);
  Eigen::MatrixXd c(n, n);
  for (auto _ : state) {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) c(i, j) = -Ciou3d(dets[i], tracks[j]);
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel("frame, n detections x n tracks");
  state.SetComplexityN(n);
}
BENCHMARK(BM_CiouCostMatrix)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(500)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oNSquared);

// ---------------------------------------------------------------------------------------------
// Graph-Laplacian refinement of n nodes from 2 agents: n/2 cars (one per 200 m^2) seen by both
// agents; 80% of them matched across agents, both boxes anchored at the pair's mean, as
// cdkf_pipeline.cpp's RefineWithLaplacian does. "FullyConnected": LaplacianParams' defaults (the
// paper's fully connected graph); "Preset": the cdkf preset's parameters (sparsified graph, if
// the preset sets min_edge_weight).
void BM_LaplacianRefine(benchmark::State& state, bool preset) {
  const int n = static_cast<int>(state.range(0));
  const int cars = n / 2;
  std::mt19937 rng(13);
  const std::vector<Box3D> truth = SceneCars(cars, 200.0, rng);
  const std::vector<Box3D> a0 = Observe(truth, 0.1, rng), a1 = Observe(truth, 0.3, rng);
  std::vector<Eigen::Vector3d> points;
  std::vector<int> agent;
  for (int a = 0; a < 2; ++a)
    for (const Box3D& b : a == 0 ? a0 : a1) {
      points.emplace_back(b.x, b.y, b.z);
      agent.push_back(a);
    }
  std::vector<LaplacianAnchor> anchors;
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < cars; ++i) {
    if (u(rng) >= 0.8) continue;
    const Eigen::Vector3d mean = 0.5 * (points[i] + points[cars + i]);
    anchors.push_back({i, mean});
    anchors.push_back({cars + i, mean});
  }
  const LaplacianParams params =
      preset ? dataset::PresetByName("cdkf")->laplacian : LaplacianParams{};
  for (auto _ : state) benchmark::DoNotOptimize(LaplacianRefine(points, agent, anchors, params));
  state.SetLabel(std::string(preset ? "cdkf preset's graph" : "fully connected graph") +
                 ", 2 agents, 80% of the nodes anchored");
  state.SetComplexityN(n);
}
BENCHMARK_CAPTURE(BM_LaplacianRefine, FullyConnected, false)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(500)
    ->Arg(1000)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);
BENCHMARK_CAPTURE(BM_LaplacianRefine, Preset, true)
    ->Arg(10)
    ->Arg(20)
    ->Arg(50)
    ->Arg(100)
    ->Arg(200)
    ->Arg(500)
    ->Arg(1000)
    ->Arg(2000)
    ->Arg(5000)
    ->Arg(10000)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);

// ---------------------------------------------------------------------------------------------
// DBSCAN over n refined centroids: n/2 cars (one per 200 m^2) seen by 2 agents, so most points
// have one neighbour within eps. The presets' eps = 1 m, min_points = 1.
void BM_Dbscan(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::mt19937 rng(17);
  const std::vector<Box3D> truth = SceneCars(n / 2, 200.0, rng);
  std::vector<Eigen::Vector3d> points;
  for (double sigma : {0.1, 0.3})
    for (const Box3D& b : Observe(truth, sigma, rng)) points.emplace_back(b.x, b.y, b.z);
  for (auto _ : state) benchmark::DoNotOptimize(Dbscan(points, 1.0, 1));
  state.SetLabel("2 agents, eps 1 m, min_points 1");
  state.SetComplexityN(n);
}
BENCHMARK(BM_Dbscan)
    ->Arg(10)
    ->Arg(30)
    ->Arg(100)
    ->Arg(300)
    ->Arg(1000)
    ->Arg(3000)
    ->Arg(10000)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity(benchmark::oAuto);

// ---------------------------------------------------------------------------------------------
// Haar refinement. The tracker denoises, per track and axis, the residual of its window's
// least-squares line (Ab3dmotTracker::RefinedPosition); the inputs here are such residuals
// (noise of 0.2 m). The cdkf preset's levels = 3, alpha = 0.25, window = 8.

std::vector<std::vector<double>> Residuals(int count, int window, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.2);
  std::vector<std::vector<double>> out(count, std::vector<double>(window));
  for (auto& s : out)
    for (double& v : s) v = noise(rng);
  return out;
}

// One axis of one track window of length W.
void BM_HaarDenoise(benchmark::State& state) {
  const int window = static_cast<int>(state.range(0));
  const auto signals = Residuals(64, window, 19);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(HaarDenoise(signals[i], 3, 0.25));
    i = (i + 1) & 63;
  }
  state.SetLabel("one axis, levels 3, alpha 0.25");
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));  // windows
}
BENCHMARK(BM_HaarDenoise)->Arg(8)->Arg(16)->Arg(32)->Arg(64);

// A frame's refinement: 3 axes of n tracks, window 8.
void BM_HaarTracks(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto signals = Residuals(3 * n, 8, 23);
  for (auto _ : state)
    for (const auto& s : signals) benchmark::DoNotOptimize(HaarDenoise(s, 3, 0.25));
  state.SetLabel("3 axes per track, window 8");
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * n);  // tracks
  state.SetComplexityN(n);
}
BENCHMARK(BM_HaarTracks)->Arg(1)->Arg(16)->Arg(64)->Arg(256)->Arg(1024)->Complexity(benchmark::oN);

// ---------------------------------------------------------------------------------------------
// One learned-filter predict + update for n tracks in one batch (the built-in weights).
void BM_LearnedKfStep(benchmark::State& state) {
  const filter::LearnedKfWeights w = *dataset::BuiltinLearnedKf();
  const int n = static_cast<int>(state.range(0));
  std::vector<filter::LearnedTrackState> tracks;
  for (int i = 0; i < n; ++i) {
    filter::State z;
    z << i, -1.0, 2.0 * i, 0.1, 4.5, 1.9, 1.6;
    tracks.push_back(filter::LearnedTrackState::Start(z));
  }
  std::vector<filter::LearnedTrackState*> ptrs;
  for (auto& t : tracks) ptrs.push_back(&t);
  std::vector<filter::State> priors;
  std::vector<const filter::State*> z(n);
  for (auto _ : state) {
    filter::PredictBatch(w, ptrs, &priors);
    for (int i = 0; i < n; ++i) {
      priors[i][0] += 0.3;  // the object moves on by 0.3 m per frame
      z[i] = &priors[i];
    }
    filter::UpdateBatch(w, ptrs, z);
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * n);  // track-steps
  state.SetComplexityN(n);
}
BENCHMARK(BM_LearnedKfStep)->Arg(1)->Arg(16)->Arg(64)->Arg(256)->Complexity(benchmark::oN);

}  // namespace
}  // namespace cdkf
