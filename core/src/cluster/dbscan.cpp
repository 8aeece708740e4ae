#include "cdkf/cluster/dbscan.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "cdkf/check.h"
#include "cdkf/geometry/grid_index.h"
#include "workspace_access.h"

namespace cdkf {

struct DbscanWorkspace::Buffers {
  std::vector<int> begin, adjacent, near;
  std::vector<char> core;
  std::vector<std::size_t> frontier;
};

DbscanWorkspace::DbscanWorkspace() = default;
DbscanWorkspace::~DbscanWorkspace() = default;
DbscanWorkspace::DbscanWorkspace(DbscanWorkspace&&) noexcept = default;
DbscanWorkspace& DbscanWorkspace::operator=(DbscanWorkspace&&) noexcept = default;

namespace {

using Buffers = WorkspaceAccess::Buffers<DbscanWorkspace>;

// Up to this many points every pair is tested directly (a frame of tens of boxes).
constexpr std::size_t kAllPairs = 64;

// Dbscan with the buffers *ws.
void Cluster(const std::vector<Eigen::Vector3d>& points, double eps, int min_points, Buffers* ws,
             std::vector<int>* labels_out) {
  CDKF_CHECK(eps >= 0.0 && min_points >= 1);
  const std::size_t n = points.size();
  // "Within eps" includes distance exactly eps, so eps = 0 joins coincident points.
  const double eps2 = eps * eps;
  // Neighbour lists (each point's own index included) in one flat array: candidates from a grid
  // over (x, z) (all pairs for a small frame), then the exact 3-D test, so the lists equal the
  // all-pairs definition.
  std::vector<int>& begin = ws->begin;
  std::vector<int>& adjacent = ws->adjacent;
  begin.assign(n + 1, 0);
  adjacent.clear();
  adjacent.reserve(4 * n);
  auto add_if_near = [&](std::size_t i, int j) {
    if ((points[i] - points[static_cast<std::size_t>(j)]).squaredNorm() <= eps2)
      adjacent.push_back(j);
  };
  if (n <= kAllPairs) {
    // Each pair's distance once: |p_i - p_j| and |p_j - p_i| are the same number (the
    // differences are exact negations), so the test is symmetric.
    char within[kAllPairs][kAllPairs];
    for (std::size_t i = 0; i < n; ++i) {
      within[i][i] = (points[i] - points[i]).squaredNorm() <= eps2;  // false for a NaN point
      for (std::size_t j = i + 1; j < n; ++j)
        within[i][j] = within[j][i] = (points[i] - points[j]).squaredNorm() <= eps2;
    }
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = 0; j < n; ++j)
        if (within[i][j]) adjacent.push_back(static_cast<int>(j));
      begin[i + 1] = static_cast<int>(adjacent.size());
    }
  } else {
    std::vector<Eigen::Vector2d> ground(n);
    for (std::size_t i = 0; i < n; ++i) ground[i] = Eigen::Vector2d(points[i].x(), points[i].z());
    const GridIndex grid(ground, eps > 0 && std::isfinite(eps) ? eps : 1.0);
    std::vector<int>& near = ws->near;
    for (std::size_t i = 0; i < n; ++i) {
      grid.Query(ground[i], eps, &near);
      for (int j : near) add_if_near(i, j);
      begin[i + 1] = static_cast<int>(adjacent.size());
    }
  }

  std::vector<char>& core = ws->core;
  core.resize(n);
  for (std::size_t i = 0; i < n; ++i) core[i] = begin[i + 1] - begin[i] >= min_points;

  // Clusters are grown one at a time, seeded at the lowest-index unlabelled core point, which
  // numbers them by their lowest-index core point. A cluster is complete before the next one
  // starts, so a border point takes the label of the first cluster that reaches it: the
  // lowest-numbered one among those it is reachable from. Only core points are expanded.
  std::vector<int>& labels = *labels_out;
  labels.assign(n, kDbscanNoise);
  std::vector<std::size_t>& frontier = ws->frontier;
  int next_cluster = 0;
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (!core[seed] || labels[seed] != kDbscanNoise) continue;
    const int cluster = next_cluster++;
    labels[seed] = cluster;
    frontier.assign(1, seed);
    while (!frontier.empty()) {
      const std::size_t i = frontier.back();
      frontier.pop_back();
      for (int k = begin[i]; k < begin[i + 1]; ++k) {
        const int j = adjacent[static_cast<std::size_t>(k)];
        if (labels[j] != kDbscanNoise) continue;
        labels[j] = cluster;
        if (core[j]) frontier.push_back(static_cast<std::size_t>(j));
      }
    }
  }
}

}  // namespace

std::vector<int> Dbscan(const std::vector<Eigen::Vector3d>& points, double eps, int min_points) {
  Buffers ws;
  std::vector<int> labels;
  Cluster(points, eps, min_points, &ws, &labels);
  return labels;
}

void Dbscan(const std::vector<Eigen::Vector3d>& points, double eps, int min_points,
            DbscanWorkspace* ws, std::vector<int>* labels) {
  Cluster(points, eps, min_points, WorkspaceAccess::Of(ws), labels);
}

}  // namespace cdkf
