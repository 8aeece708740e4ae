// Tests of DBSCAN (dbscan.h): against a brute-force reference on random point sets (uniform,
// blobs and integer lattices with exact ties at eps), checking first the partition of the core
// points up to relabelling and then the documented numbering; connected components for
// min_points == 1; and the small cases: empty input, identical points, eps = 0, noise, and a
// border point between two clusters.
#include "cdkf/cluster/dbscan.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace cdkf {
namespace {

using Points = std::vector<Eigen::Vector3d>;

// Formats the input of a failing case with full precision, so that it can be pasted into a test.
std::string CaseToString(const Points& points, double eps, int min_points) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "eps = %.17g, min_points = %d, %zu points:\n", eps, min_points,
                points.size());
  std::string out = buf;
  for (size_t i = 0; i < points.size(); ++i) {
    std::snprintf(buf, sizeof(buf), "  [%zu] {%.17g, %.17g, %.17g}\n", i, points[i].x(),
                  points[i].y(), points[i].z());
    out += buf;
  }
  return out;
}

std::string LabelsToString(const std::vector<int>& labels) {
  std::string out = "{";
  for (size_t i = 0; i < labels.size(); ++i) out += (i ? ", " : "") + std::to_string(labels[i]);
  return out + "}";
}

// Union-find over point indices, for the reference.
class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int i) {
    while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
    return i;
  }
  void Join(int i, int j) {
    i = Find(i);
    j = Find(j);
    if (i != j) parent_[std::max(i, j)] = std::min(i, j);
  }

 private:
  std::vector<int> parent_;
};

struct Reference {
  std::vector<bool> core;
  std::vector<int> labels;
};

// DBSCAN by its definition, written differently from the library: an explicit neighbourhood
// matrix (distance by norm() rather than squared), union-find over pairs of core points, and the
// numbering restated from dbscan.h.
Reference BruteForceDbscan(const Points& points, double eps, int min_points) {
  const int n = static_cast<int>(points.size());
  std::vector<std::vector<bool>> near(n, std::vector<bool>(n));
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) near[i][j] = (points[i] - points[j]).norm() <= eps;
  }
  Reference ref;
  ref.core.assign(n, false);
  for (int i = 0; i < n; ++i) {
    ref.core[i] = std::count(near[i].begin(), near[i].end(), true) >= min_points;
  }
  DisjointSets sets(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (ref.core[i] && ref.core[j] && near[i][j]) sets.Join(i, j);
    }
  }
  // Clusters numbered in the order of their lowest-index core point.
  std::map<int, int> cluster_of_root;
  for (int i = 0; i < n; ++i) {
    if (ref.core[i] && !cluster_of_root.count(sets.Find(i))) {
      const int next = static_cast<int>(cluster_of_root.size());
      cluster_of_root[sets.Find(i)] = next;
    }
  }
  ref.labels.assign(n, kDbscanNoise);
  for (int i = 0; i < n; ++i) {
    if (ref.core[i]) {
      ref.labels[i] = cluster_of_root[sets.Find(i)];
      continue;
    }
    // A border point: the lowest-numbered cluster among the core points within eps.
    for (int j = 0; j < n; ++j) {
      if (!ref.core[j] || !near[i][j]) continue;
      const int cluster = cluster_of_root[sets.Find(j)];
      if (ref.labels[i] == kDbscanNoise || cluster < ref.labels[i]) ref.labels[i] = cluster;
    }
  }
  return ref;
}

// Empty when the core points of `labels` form the same partition as those of `ref` (the same
// clusters up to a renaming of the cluster numbers, and no core point labelled noise); otherwise
// a description of the first difference.
std::string CorePartitionDifference(const std::vector<int>& labels, const Reference& ref) {
  std::map<int, int> to_ref;
  std::map<int, int> from_ref;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (!ref.core[i]) continue;
    const int got = labels[i];
    const int want = ref.labels[i];
    if (got == kDbscanNoise) return "core point " + std::to_string(i) + " labelled noise";
    const auto [it, inserted] = to_ref.emplace(got, want);
    const auto [jt, inserted_back] = from_ref.emplace(want, got);
    if (it->second != want || jt->second != got) {
      return "core point " + std::to_string(i) + " has label " + std::to_string(got) +
             ", but that label stands for reference cluster " + std::to_string(it->second) +
             " and reference cluster " + std::to_string(want) + " for label " +
             std::to_string(jt->second);
    }
  }
  return "";
}

void ExpectMatchesReference(const Points& points, double eps, int min_points) {
  const std::vector<int> labels = Dbscan(points, eps, min_points);
  const Reference ref = BruteForceDbscan(points, eps, min_points);
  ASSERT_EQ(labels.size(), points.size()) << CaseToString(points, eps, min_points);
  const std::string difference = CorePartitionDifference(labels, ref);
  EXPECT_EQ(difference, "") << CaseToString(points, eps, min_points) << "labels    "
                            << LabelsToString(labels) << "\nreference "
                            << LabelsToString(ref.labels);
  // The documented numbering, border points and noise included.
  EXPECT_EQ(labels, ref.labels) << CaseToString(points, eps, min_points) << "labels    "
                                << LabelsToString(labels) << "\nreference "
                                << LabelsToString(ref.labels);
}

enum class Layout { kUniform, kBlobs, kLattice };

Points RandomPoints(std::mt19937& rng, int n, Layout layout) {
  Points points;
  points.reserve(n);
  switch (layout) {
    case Layout::kUniform: {
      std::uniform_real_distribution<double> coord(0.0, 8.0);
      for (int i = 0; i < n; ++i) points.emplace_back(coord(rng), coord(rng), coord(rng));
      break;
    }
    case Layout::kBlobs: {
      // A few Gaussian blobs of different spread, points interleaved in index order.
      std::uniform_real_distribution<double> centre(0.0, 12.0);
      std::uniform_real_distribution<double> spread(0.2, 1.5);
      std::uniform_int_distribution<int> blob_count(1, 5);
      const int blobs = blob_count(rng);
      std::vector<Eigen::Vector3d> centres;
      std::vector<double> sigmas;
      for (int b = 0; b < blobs; ++b) {
        centres.emplace_back(centre(rng), centre(rng), centre(rng));
        sigmas.push_back(spread(rng));
      }
      std::uniform_int_distribution<int> pick(0, blobs - 1);
      std::normal_distribution<double> unit(0.0, 1.0);
      for (int i = 0; i < n; ++i) {
        const int b = pick(rng);
        points.push_back(centres[b] + sigmas[b] * Eigen::Vector3d(unit(rng), unit(rng), unit(rng)));
      }
      break;
    }
    case Layout::kLattice: {
      // Integer points: many pairs exactly eps apart (squared distances are exact), and repeats.
      std::uniform_int_distribution<int> coord(0, 4);
      for (int i = 0; i < n; ++i) points.emplace_back(coord(rng), coord(rng), coord(rng));
      break;
    }
  }
  return points;
}

// ---------------------------------------------------------------------------------------------
// Against the reference.

TEST(DbscanTest, MatchesBruteForceReferenceOnRandomPointSets) {
  std::mt19937 rng(20240612);
  std::uniform_int_distribution<int> size(0, 60);
  int clustered_cases = 0;
  int cases_with_border_and_noise = 0;
  for (Layout layout : {Layout::kUniform, Layout::kBlobs, Layout::kLattice}) {
    for (int trial = 0; trial < 60; ++trial) {
      const Points points = RandomPoints(rng, size(rng), layout);
      const std::vector<double> eps_values = layout == Layout::kLattice
                                                 ? std::vector<double>{0.0, 1.0, 2.0, 3.0}
                                                 : std::vector<double>{0.3, 0.8, 1.5, 3.0};
      for (double eps : eps_values) {
        for (int min_points : {1, 2, 3, 5}) {
          ExpectMatchesReference(points, eps, min_points);
          if (HasFailure()) return;  // one reported case is enough
          const Reference ref = BruteForceDbscan(points, eps, min_points);
          const int clusters =
              points.empty() ? 0 : 1 + *std::max_element(ref.labels.begin(), ref.labels.end());
          if (clusters > 1) ++clustered_cases;
          bool border = false;
          bool noise = false;
          for (size_t i = 0; i < points.size(); ++i) {
            border |= !ref.core[i] && ref.labels[i] != kDbscanNoise;
            noise |= ref.labels[i] == kDbscanNoise;
          }
          if (border && noise) ++cases_with_border_and_noise;
        }
      }
    }
  }
  // The inputs are meant to exercise several clusters, border points and noise.
  EXPECT_GT(clustered_cases, 300);
  EXPECT_GT(cases_with_border_and_noise, 100);
}

TEST(DbscanTest, MinPointsOneGivesConnectedComponentsOfEpsGraph) {
  std::mt19937 rng(99);
  std::uniform_int_distribution<int> size(1, 60);
  for (int trial = 0; trial < 200; ++trial) {
    const Layout layout = trial % 2 == 0 ? Layout::kUniform : Layout::kBlobs;
    const Points points = RandomPoints(rng, size(rng), layout);
    for (double eps : {0.5, 1.0, 2.0}) {
      const std::vector<int> labels = Dbscan(points, eps, 1);
      // Components by depth-first search over the eps-graph, numbered by their lowest index
      // (the search starts from each unvisited point in index order).
      const int n = static_cast<int>(points.size());
      std::vector<int> component(n, -1);
      int components = 0;
      for (int start = 0; start < n; ++start) {
        if (component[start] != -1) continue;
        std::vector<int> stack = {start};
        component[start] = components;
        while (!stack.empty()) {
          const int i = stack.back();
          stack.pop_back();
          for (int j = 0; j < n; ++j) {
            if (component[j] == -1 && (points[i] - points[j]).norm() <= eps) {
              component[j] = components;
              stack.push_back(j);
            }
          }
        }
        ++components;
      }
      ASSERT_EQ(labels, component)
          << CaseToString(points, eps, 1) << "labels     " << LabelsToString(labels)
          << "\ncomponents " << LabelsToString(component);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Small cases.

TEST(DbscanTest, EmptyInputGivesNoLabels) {
  for (double eps : {0.0, 1.0}) {
    for (int min_points : {1, 2, 5}) EXPECT_TRUE(Dbscan({}, eps, min_points).empty());
  }
}

TEST(DbscanTest, IdenticalPointsFormOneCluster) {
  const Points points(10, Eigen::Vector3d(1.5, -2.0, 3.25));
  for (double eps : {0.0, 0.5, 100.0}) {
    for (int min_points = 1; min_points <= 10; ++min_points) {
      EXPECT_EQ(Dbscan(points, eps, min_points), std::vector<int>(10, 0))
          << CaseToString(points, eps, min_points);
    }
    // Fewer points than min_points: none is a core point.
    EXPECT_EQ(Dbscan(points, eps, 11), std::vector<int>(10, kDbscanNoise))
        << CaseToString(points, eps, 11);
  }
}

TEST(DbscanTest, ZeroEpsSeparatesDistinctPoints) {
  std::mt19937 rng(3);
  const Points points = RandomPoints(rng, 40, Layout::kUniform);
  std::vector<int> singletons(points.size());
  std::iota(singletons.begin(), singletons.end(), 0);
  EXPECT_EQ(Dbscan(points, 0.0, 1), singletons) << CaseToString(points, 0.0, 1);
  EXPECT_EQ(Dbscan(points, 0.0, 2), std::vector<int>(points.size(), kDbscanNoise))
      << CaseToString(points, 0.0, 2);
  // Repeated points join at eps = 0: the two copies of point 0 share cluster 0.
  Points repeated = {{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {2.0, 0.0, 0.0}};
  EXPECT_EQ(Dbscan(repeated, 0.0, 1), (std::vector<int>{0, 1, 0, 2}));
  EXPECT_EQ(Dbscan(repeated, 0.0, 2), (std::vector<int>{0, kDbscanNoise, 0, kDbscanNoise}));
}

TEST(DbscanTest, PointsExactlyEpsApartAreNeighbours) {
  // "Within eps" includes the distance eps itself.
  const Points chain = {{0.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {2.0, 0.0, 0.0}, {2.0, 0.0, 1.0}};
  EXPECT_EQ(Dbscan(chain, 1.0, 1), (std::vector<int>{0, 0, 0, 0}));
  EXPECT_EQ(Dbscan(chain, 1.0, 3), (std::vector<int>{0, 0, 0, 0}));
  EXPECT_EQ(Dbscan(chain, std::nextafter(1.0, 0.0), 1), (std::vector<int>{0, 1, 2, 3}));
}

TEST(DbscanTest, IsolatedPointsAreNoiseWhenMinPointsAboveOne) {
  EXPECT_EQ(kDbscanNoise, -1);
  const Points points = {{10.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.3, 0.0, 0.0},
                         {0.0, 0.4, 0.0},  {0.0, 0.0, 5.0}, {10.0, 0.0, 0.6}};
  // Points 1..3 are a cluster; 0 and 5 are a pair, which is a cluster for min_points 2 only.
  EXPECT_EQ(Dbscan(points, 1.0, 1), (std::vector<int>{0, 1, 1, 1, 2, 0}));
  EXPECT_EQ(Dbscan(points, 1.0, 2), (std::vector<int>{0, 1, 1, 1, kDbscanNoise, 0}));
  EXPECT_EQ(Dbscan(points, 1.0, 3),
            (std::vector<int>{kDbscanNoise, 0, 0, 0, kDbscanNoise, kDbscanNoise}));
  EXPECT_EQ(Dbscan(points, 1.0, 4), std::vector<int>(6, kDbscanNoise));
}

TEST(DbscanTest, BorderPointJoinsLowestNumberedCluster) {
  // Two clusters on the x axis, min_points 4, eps 1: a1..a4 around x = -1.3, b1..b4 mirrored,
  // and p at the origin within eps of a1 and b1 only, so p is a border point of both.
  const Eigen::Vector3d a1(-0.9, 0.0, 0.0), a2(-1.4, 0.0, 0.0), a3(-1.8, 0.0, 0.0),
      a4(-1.1, 0.3, 0.0);
  const Eigen::Vector3d b1(0.9, 0.0, 0.0), b2(1.4, 0.0, 0.0), b3(1.8, 0.0, 0.0), b4(1.1, 0.3, 0.0);
  const Eigen::Vector3d p(0.0, 0.0, 0.0);
  // Cluster a has the lower-index core point: p joins cluster 0, which is a.
  const Points a_first = {p, a3, b2, a1, b1, a2, b3, a4, b4};
  EXPECT_EQ(Dbscan(a_first, 1.0, 4), (std::vector<int>{0, 0, 1, 0, 1, 0, 1, 0, 1}))
      << CaseToString(a_first, 1.0, 4);
  // The same points with b's first: p joins b, now cluster 0.
  const Points b_first = {p, b3, a2, b1, a1, b2, a3, b4, a4};
  EXPECT_EQ(Dbscan(b_first, 1.0, 4), (std::vector<int>{0, 0, 1, 0, 1, 0, 1, 0, 1}))
      << CaseToString(b_first, 1.0, 4);
  // With p placed after all core points the numbering is unchanged.
  const Points p_last = {b3, a2, b1, a1, b2, a3, b4, a4, p};
  EXPECT_EQ(Dbscan(p_last, 1.0, 4), (std::vector<int>{0, 1, 0, 1, 0, 1, 0, 1, 0}))
      << CaseToString(p_last, 1.0, 4);
  // min_points 3 makes p a core point, which merges everything into one cluster.
  EXPECT_EQ(Dbscan(a_first, 1.0, 3), std::vector<int>(9, 0)) << CaseToString(a_first, 1.0, 3);
}

}  // namespace
}  // namespace cdkf
