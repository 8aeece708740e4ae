#include "cdkf/cluster/dbscan.h"

#include <cstddef>

#include "cdkf/check.h"

namespace cdkf {

std::vector<int> Dbscan(const std::vector<Eigen::Vector3d>& points, double eps, int min_points) {
  CDKF_CHECK(eps >= 0.0 && min_points >= 1);
  const std::size_t n = points.size();
  // "Within eps" includes distance exactly eps, so eps = 0 joins coincident points.
  const double eps2 = eps * eps;
  const auto neighbours = [&](std::size_t i, std::size_t j) {
    return (points[i] - points[j]).squaredNorm() <= eps2;
  };

  std::vector<bool> core(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    int count = 0;
    for (std::size_t j = 0; j < n && count < min_points; ++j) {
      if (neighbours(i, j)) ++count;
    }
    core[i] = count >= min_points;
  }

  // Clusters are grown one at a time, seeded at the lowest-index unlabelled core point, which
  // numbers them by their lowest-index core point. A cluster is complete before the next one
  // starts, so a border point takes the label of the first cluster that reaches it: the
  // lowest-numbered one among those it is reachable from. Only core points are expanded.
  std::vector<int> labels(n, kDbscanNoise);
  std::vector<std::size_t> frontier;
  int next_cluster = 0;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (!core[seed] || labels[seed] != kDbscanNoise) continue;
    const int cluster = next_cluster++;
    labels[seed] = cluster;
    frontier.assign(1, seed);
    while (!frontier.empty()) {
      const std::size_t i = frontier.back();
      frontier.pop_back();
      for (std::size_t j = 0; j < n; ++j) {
        if (labels[j] != kDbscanNoise || !neighbours(i, j)) continue;
        labels[j] = cluster;
        if (core[j]) frontier.push_back(j);
      }
    }
  }
  return labels;
}

}  // namespace cdkf
