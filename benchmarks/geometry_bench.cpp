// Kernels of the AB3DMOT pipeline: 3D IoU / GIoU and the two assignment solvers.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/assoc/munkres.h"
#include "cdkf/geometry/iou.h"

namespace cdkf {
namespace {

std::vector<Box3D> RandomBoxes(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> pos(-3, 3), size(1.5, 5), yaw(-3.1, 3.1);
  std::vector<Box3D> boxes;
  for (int i = 0; i < n; ++i)
    boxes.push_back(Box3D{pos(rng), -1 + 0.2 * pos(rng), pos(rng), size(rng), size(rng) / 2,
                          1.5, yaw(rng)});
  return boxes;
}

void BM_Iou3d(benchmark::State& state) {
  const auto a = RandomBoxes(256, 1), b = RandomBoxes(256, 2);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Iou3d(a[i & 255], b[i & 255]));
    ++i;
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_Iou3d);

void BM_Giou3d(benchmark::State& state) {
  const auto a = RandomBoxes(256, 3), b = RandomBoxes(256, 4);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Giou3d(a[i & 255], b[i & 255]));
    ++i;
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()));
}
BENCHMARK(BM_Giou3d);

Eigen::MatrixXd RandomCost(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixXd c(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) c(i, j) = u(rng);
  return c;
}

// SciPy's shortest augmenting path (the tracker's solver): the baseline of the Munkres row below.
void BM_LinearSumAssignment(benchmark::State& state) {
  const Eigen::MatrixXd c = RandomCost(static_cast<int>(state.range(0)), 5);
  for (auto _ : state) benchmark::DoNotOptimize(LinearSumAssignment(c));
}
BENCHMARK(BM_LinearSumAssignment)->Arg(8)->Arg(32)->Arg(128);

// munkres.py's algorithm (the evaluator's solver), on the same matrices.
void BM_Munkres(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Eigen::MatrixXd c = RandomCost(n, 5);
  std::vector<std::vector<double>> rows(n, std::vector<double>(n));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) rows[i][j] = c(i, j);
  for (auto _ : state) benchmark::DoNotOptimize(MunkresAssignment(rows));
}
BENCHMARK(BM_Munkres)->Arg(8)->Arg(32)->Arg(128);

}  // namespace
}  // namespace cdkf
