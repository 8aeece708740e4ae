// The spatial gate and the per-component assignment: the gate never drops a pair that passes the
// threshold (checked against all pairs), the sparse solution equals the dense one where they
// must agree, and the grid index returns exactly the points within the radius.
#include "cdkf/assoc/sparse_assignment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "cdkf/cluster/dbscan.h"
#include "cdkf/fusion/graph_laplacian.h"
#include "cdkf/geometry/ciou.h"
#include "cdkf/geometry/grid_index.h"

namespace cdkf {
namespace {

// Boxes at a density of one per `area` m^2 on a square, cars and a few odd sizes.
std::vector<Box3D> Scene(int n, double area, unsigned seed) {
  std::mt19937 rng(seed);
  const double side = std::sqrt(n * area);
  std::uniform_real_distribution<double> pos(0, side), yaw(-3.2, 3.2), u(0, 1);
  std::vector<Box3D> boxes;
  for (int i = 0; i < n; ++i) {
    const double scale = u(rng) < 0.1 ? 0.2 + 3 * u(rng) : 1.0;  // pedestrians, trucks
    boxes.push_back(Box3D{pos(rng), 1.0 + u(rng), pos(rng), scale * (3.5 + 2 * u(rng)),
                          scale * (1.6 + 0.5 * u(rng)), 1.4 + 0.6 * u(rng), yaw(rng)});
  }
  return boxes;
}

// The same boxes moved a little (a next frame or another agent's view).
std::vector<Box3D> Jitter(const std::vector<Box3D>& in, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, sigma);
  std::vector<Box3D> out = in;
  for (Box3D& b : out) {
    b.x += g(rng);
    b.z += g(rng);
    b.y += 0.2 * g(rng);
    b.yaw += 0.3 * g(rng);
  }
  std::shuffle(out.begin(), out.end(), rng);
  return out;
}

TEST(CiouCandidatesTest, TheGateKeepsEveryPairThatPassesTheThreshold) {
  for (double t : {0.3, 0.0, -0.2, -0.5, -0.8, -0.95, -1.0, -1.5}) {
    for (unsigned seed = 1; seed <= 4; ++seed) {
      const std::vector<Box3D> a = Scene(150, seed * 40.0, seed);
      const std::vector<Box3D> b = Jitter(a, 1.5 * seed, seed + 10);
      for (bool as_float : {false, true}) {
        std::set<std::pair<int, int>> expected;
        for (int r = 0; r < static_cast<int>(a.size()); ++r)
          for (int c = 0; c < static_cast<int>(b.size()); ++c) {
            double v = Ciou3d(a[r], b[c]);
            if (as_float) v = static_cast<float>(v);
            if (v >= t) expected.insert({r, c});
          }
        std::set<std::pair<int, int>> got;
        for (const CandidatePair& p : CiouCandidates(a, b, t, as_float)) {
          got.insert({p.row, p.col});
          double v = Ciou3d(a[p.row], b[p.col]);
          if (as_float) v = static_cast<float>(v);
          EXPECT_EQ(p.cost, -v);
        }
        EXPECT_EQ(got, expected) << "threshold " << t << " seed " << seed;
      }
    }
  }
}

TEST(CiouCandidatesTest, EmptyAndDegenerateInputs) {
  EXPECT_TRUE(CiouCandidates({}, Scene(3, 50, 1), 0, false).empty());
  EXPECT_TRUE(CiouCandidates(Scene(3, 50, 1), {}, 0, false).empty());
  // Far-out coordinates do not break the grid: the pair is found.
  const Box3D far{1e300, 0, -1e300, 4, 2, 1.5, 0};
  EXPECT_EQ(CiouCandidates({far}, {far}, 0.5, false).size(), 1u);
}

TEST(SparseAssignmentTest, SingleComponentWithAllPairsEqualsDenseAssignment) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int n : {1, 2, 5, 9}) {
    for (int m : {1, 3, 9}) {
      Eigen::MatrixXd cost(n, m);
      std::vector<CandidatePair> pairs;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
          cost(i, j) = u(rng);
          pairs.push_back({i, j, cost(i, j)});
        }
      EXPECT_EQ(SparseAssignment(n, m, pairs), LinearSumAssignment(cost)) << n << "x" << m;
    }
  }
}

TEST(SparseAssignmentTest, ComponentsAreSolvedApartAndOnlyCandidatesAreKept) {
  // Two components: rows {0, 1} x cols {0, 1}, and row 3 x col 4. Row 2 and cols 2, 3 are alone.
  const std::vector<CandidatePair> pairs = {{0, 0, -0.9}, {0, 1, -0.8}, {1, 0, -0.7}, {3, 4, -0.1}};
  const std::vector<Assignment> got = SparseAssignment(4, 5, pairs);
  // Max cardinality first: row 1 can only take col 0, so row 0 takes col 1.
  EXPECT_EQ(got, (std::vector<Assignment>{{0, 1}, {1, 0}, {3, 4}}));
  // With a finite cost for a missing pair, leaving row 1 out can be cheaper.
  EXPECT_EQ(SparseAssignment(4, 5, pairs, 0.5), (std::vector<Assignment>{{0, 1}, {1, 0}, {3, 4}}));
  EXPECT_EQ(SparseAssignment(4, 5, {{0, 0, -0.9}, {0, 1, -0.1}, {1, 0, -0.1}}, 0.0),
            (std::vector<Assignment>{{0, 0}}));
  EXPECT_TRUE(SparseAssignment(3, 3, {}).empty());
}

TEST(GridIndexTest, QueriesReturnExactlyThePointsWithinTheRadius) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-50, 50);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 500; ++i) pts.emplace_back(u(rng), u(rng));
  pts.emplace_back(std::numeric_limits<double>::quiet_NaN(), 0);  // never within any radius
  pts.emplace_back(1e200, 0);
  for (double cell : {0.5, 3.0, 40.0}) {
    const GridIndex grid(pts, cell);
    std::vector<int> got;
    for (double r : {0.0, 1.0, 7.5, 30.0, 1e250}) {
      for (int q = 0; q < 20; ++q) {
        const Eigen::Vector2d c(u(rng), u(rng));
        grid.Query(c, r, &got);
        std::vector<int> expected;
        for (int j = 0; j < static_cast<int>(pts.size()); ++j)
          if ((pts[j] - c).squaredNorm() <= r * r) expected.push_back(j);
        EXPECT_EQ(got, expected) << "cell " << cell << " radius " << r;
      }
    }
  }
}

// The brute-force DBSCAN of dbscan.h's definition, to compare the grid version with.
std::vector<int> BruteDbscan(const std::vector<Eigen::Vector3d>& p, double eps, int min_points) {
  const size_t n = p.size();
  auto nb = [&](size_t i, size_t j) { return (p[i] - p[j]).squaredNorm() <= eps * eps; };
  std::vector<bool> core(n);
  for (size_t i = 0; i < n; ++i) {
    int c = 0;
    for (size_t j = 0; j < n; ++j) c += nb(i, j);
    core[i] = c >= min_points;
  }
  std::vector<int> label(n, kDbscanNoise);
  int next = 0;
  for (size_t s = 0; s < n; ++s) {
    if (!core[s] || label[s] != kDbscanNoise) continue;
    const int k = next++;
    label[s] = k;
    std::vector<size_t> f{s};
    while (!f.empty()) {
      const size_t i = f.back();
      f.pop_back();
      for (size_t j = 0; j < n; ++j)
        if (label[j] == kDbscanNoise && nb(i, j)) {
          label[j] = k;
          if (core[j]) f.push_back(j);
        }
    }
  }
  return label;
}

TEST(DbscanGridTest, LabelsEqualTheAllPairsDefinition) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 60);
  for (int n : {0, 1, 40, 600}) {
    std::vector<Eigen::Vector3d> p;
    for (int i = 0; i < n; ++i) p.emplace_back(u(rng), 0.05 * u(rng), u(rng));
    for (double eps : {0.0, 1.0, 2.5}) {
      for (int mp : {1, 2, 4})
        EXPECT_EQ(Dbscan(p, eps, mp), BruteDbscan(p, eps, mp)) << n << " " << eps;
    }
  }
}

TEST(LaplacianSparsifyTest, DroppingNegligibleEdgesMovesPositionsByMicrometresAtMost) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 120), shift(-0.5, 0.5);
  std::vector<Eigen::Vector3d> points;
  std::vector<int> agent;
  std::vector<LaplacianAnchor> anchors;
  for (int i = 0; i < 200; ++i) {
    points.emplace_back(u(rng), -1.0, u(rng));
    agent.push_back(i % 2);
    if (i % 3 == 0)
      anchors.push_back({i, points.back() + Eigen::Vector3d(shift(rng), 0, shift(rng))});
  }
  // A far-away group without anchors keeps its positions exactly.
  for (int i = 0; i < 5; ++i) {
    points.emplace_back(5000.0 + i, -1.0, 5000.0);
    agent.push_back(0);
  }
  LaplacianParams dense;
  LaplacianParams sparse = dense;
  sparse.min_edge_weight = 1e-6;
  const auto a = LaplacianRefine(points, agent, anchors, dense);
  const auto b = LaplacianRefine(points, agent, anchors, sparse);
  double worst = 0;
  for (size_t i = 0; i < points.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
  EXPECT_LT(worst, 1e-5);
  for (size_t i = 200; i < points.size(); ++i) EXPECT_EQ(b[i], points[i]);
  // A component above the dense limit goes through conjugate gradients: the same answer.
  std::vector<Eigen::Vector3d> many;
  std::vector<int> many_agent;
  std::vector<LaplacianAnchor> many_anchors;
  for (int i = 0; i < kDenseComponent + 100; ++i) {
    many.emplace_back(u(rng) * 2, -1.0, u(rng) * 2);
    many_agent.push_back(i % 2);
    if (i % 4 == 0) many_anchors.push_back({i, many.back() + Eigen::Vector3d(0.3, 0, -0.2)});
  }
  const auto c = LaplacianRefine(many, many_agent, many_anchors, dense);
  const auto d = LaplacianRefine(many, many_agent, many_anchors, sparse);
  worst = 0;
  for (size_t i = 0; i < many.size(); ++i) worst = std::max(worst, (c[i] - d[i]).norm());
  EXPECT_LT(worst, 1e-5);
}

}  // namespace
}  // namespace cdkf
