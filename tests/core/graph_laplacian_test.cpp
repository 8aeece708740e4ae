// Tests of the graph-Laplacian refinement (graph_laplacian.h): no anchors leave the positions
// unchanged, strong anchors win, translation equivariance, closed forms for one and two nodes and
// for unit weights, the optimality conditions against a reference Laplacian built row by row from
// delta_i = sum_j w_ij (v_i - v_j), and the repair of a known inter-agent offset, including how
// cross_agent_factor and anchor_weight change it. Random inputs are seeded; failures print them.
#include "cdkf/fusion/graph_laplacian.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace cdkf {
namespace {

using Points = std::vector<Eigen::Vector3d>;
using Anchors = std::vector<LaplacianAnchor>;

std::string VecToString(const Eigen::Vector3d& v) {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "{%.17g, %.17g, %.17g}", v.x(), v.y(), v.z());
  return buf;
}

// The whole input of one call, with full precision, so that it can be pasted back into a test.
std::string InputToString(const Points& points, const std::vector<int>& agent,
                          const Anchors& anchors, const LaplacianParams& params) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "params{edge_scale=%.17g, cross_agent_factor=%.17g, anchor_weight=%.17g, "
                "regularization=%.17g}\n",
                params.edge_scale, params.cross_agent_factor, params.anchor_weight,
                params.regularization);
  std::string s = buf;
  for (std::size_t i = 0; i < points.size(); ++i) {
    s += "  point " + std::to_string(i) + " agent " + std::to_string(agent[i]) + " " +
         VecToString(points[i]) + "\n";
  }
  for (const LaplacianAnchor& a : anchors) {
    s += "  anchor node " + std::to_string(a.node) + " -> " + VecToString(a.target) + "\n";
  }
  return s;
}

struct Scene {
  Points points;
  std::vector<int> agent;
};

// `n` points in a box of half-width `half_width` [m] (flatter in z, like road scenes), detected
// by agents 0 .. num_agents-1 at random.
Scene RandomScene(std::mt19937& rng, int n, double half_width, int num_agents) {
  std::uniform_real_distribution<double> u(-half_width, half_width);
  std::uniform_int_distribution<int> a(0, num_agents - 1);
  Scene scene;
  for (int i = 0; i < n; ++i) {
    scene.points.emplace_back(u(rng), u(rng), 0.1 * u(rng));
    scene.agent.push_back(a(rng));
  }
  return scene;
}

// Anchors on a random subset of the nodes (each with probability `fraction`), each target a random
// shift of up to `shift` [m] per axis from the node's own position.
Anchors RandomAnchors(std::mt19937& rng, const Points& points, double fraction, double shift) {
  std::bernoulli_distribution pick(fraction);
  std::uniform_real_distribution<double> d(-shift, shift);
  Anchors anchors;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!pick(rng)) continue;
    anchors.push_back({static_cast<int>(i), points[i] + Eigen::Vector3d(d(rng), d(rng), d(rng))});
  }
  return anchors;
}

// Reference edge weight, written from the header's definition.
double RefWeight(const Points& v0, const std::vector<int>& agent, std::size_t i, std::size_t j,
                 const LaplacianParams& params) {
  double w = 1.0;
  if (params.edge_scale > 0.0) {
    w = std::exp(-(v0[i] - v0[j]).squaredNorm() / (2.0 * params.edge_scale * params.edge_scale));
  }
  if (agent[i] != agent[j]) w *= params.cross_agent_factor;
  return w;
}

// Reference Laplacian applied to x one row at a time: (L x)_i = sum_j w_ij (x_i - x_j), the
// paper's differential coordinate of node i. The weights always come from v0.
Points ApplyRefLaplacian(const Points& v0, const std::vector<int>& agent, const Points& x,
                         const LaplacianParams& params) {
  Points out(x.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (std::size_t j = 0; j < x.size(); ++j) {
      if (j == i) continue;
      out[i] += RefWeight(v0, agent, i, j, params) * (x[i] - x[j]);
    }
  }
  return out;
}

// Gradient / 2 of the header's objective at v:
//   L^T (L v - delta) + anchor_weight^2 S (v - c) + regularization^2 (v - v0), delta = L v0.
// L is symmetric, so L^T applies as L. Zero at the minimiser.
Points RefGradient(const Points& v0, const std::vector<int>& agent, const Anchors& anchors,
                   const LaplacianParams& params, const Points& v) {
  const Points lv = ApplyRefLaplacian(v0, agent, v, params);
  const Points delta = ApplyRefLaplacian(v0, agent, v0, params);
  Points r(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) r[i] = lv[i] - delta[i];
  Points g = ApplyRefLaplacian(v0, agent, r, params);
  const double reg2 = params.regularization * params.regularization;
  for (std::size_t i = 0; i < v.size(); ++i) g[i] += reg2 * (v[i] - v0[i]);
  const double a2 = params.anchor_weight * params.anchor_weight;
  for (const LaplacianAnchor& a : anchors) {
    const auto k = static_cast<std::size_t>(a.node);
    g[k] += a2 * (v[k] - a.target);
  }
  return g;
}

double MaxDistance(const Points& a, const Points& b) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

TEST(GraphLaplacianTest, EmptyInputGivesEmptyOutput) {
  EXPECT_TRUE(LaplacianRefine({}, {}, {}, LaplacianParams{}).empty());
}

TEST(GraphLaplacianTest, NoAnchorsLeavePositionsUnchanged) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> size(1, 40);
  for (double edge_scale : {0.0, 10.0, 2.0}) {  // unit and Gaussian weights
    for (double cross : {1.0, 0.5, 0.0}) {
      for (double half_width : {15.0, 1000.0}) {
        for (int trial = 0; trial < 10; ++trial) {
          const Scene s = RandomScene(rng, size(rng), half_width, 3);
          LaplacianParams params;
          params.edge_scale = edge_scale;
          params.cross_agent_factor = cross;
          const Points out = LaplacianRefine(s.points, s.agent, {}, params);
          ASSERT_EQ(out.size(), s.points.size());
          EXPECT_LE(MaxDistance(out, s.points), 1e-9)
              << InputToString(s.points, s.agent, {}, params);
        }
      }
    }
  }
}

// One node has no edges, so L = 0: v = (a^2 c + r^2 v0) / (a^2 + r^2).
TEST(GraphLaplacianTest, SingleNodeClosedForm) {
  const Points v0 = {Eigen::Vector3d(3.0, -2.0, 0.5)};
  const std::vector<int> agent = {0};
  LaplacianParams params;
  EXPECT_LE(MaxDistance(LaplacianRefine(v0, agent, {}, params), v0), 1e-15);

  const Eigen::Vector3d c(4.0, 1.0, -1.0);
  for (double a : {0.0, 1e-3, 0.5, 1.0, 100.0}) {
    params.anchor_weight = a;
    const Anchors anchors = {{0, c}};
    const double a2 = a * a;
    const double r2 = params.regularization * params.regularization;
    const Eigen::Vector3d expected = (a2 * c + r2 * v0[0]) / (a2 + r2);
    const Points out = LaplacianRefine(v0, agent, anchors, params);
    ASSERT_EQ(out.size(), 1u);
    EXPECT_LE((out[0] - expected).norm(), 1e-12) << InputToString(v0, agent, anchors, params);
  }
}

// Two nodes, edge weight w, node 0 anchored at v0_0 + e. With k = 2 w^2 (L^2 = k [1 -1; -1 1])
// the displacements are u0 = (k + r^2) a^2 e / det, u1 = k a^2 e / det,
// det = (k + a^2 + r^2)(k + r^2) - k^2.
Points TwoNodeClosedForm(const Points& v0, const Eigen::Vector3d& e, double w,
                         const LaplacianParams& params) {
  const double k = 2.0 * w * w;
  const double a2 = params.anchor_weight * params.anchor_weight;
  const double r2 = params.regularization * params.regularization;
  const double det = (k + a2 + r2) * (k + r2) - k * k;
  return {v0[0] + (k + r2) * a2 / det * e, v0[1] + k * a2 / det * e};
}

TEST(GraphLaplacianTest, TwoNodesClosedForm) {
  const Points v0 = {Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(6.0, -3.0, 1.0)};
  const Eigen::Vector3d e(0.7, -0.4, 0.2);
  const Anchors anchors = {{0, v0[0] + e}};
  for (const std::vector<int>& agent : {std::vector<int>{0, 0}, std::vector<int>{0, 1}}) {
    for (double edge_scale : {10.0, 3.0, 0.0}) {
      for (double cross : {1.0, 0.3, 0.0}) {
        for (double a : {0.5, 1.0, 10.0}) {
          LaplacianParams params;
          params.edge_scale = edge_scale;
          params.cross_agent_factor = cross;
          params.anchor_weight = a;
          double w =
              edge_scale > 0.0
                  ? std::exp(-(v0[0] - v0[1]).squaredNorm() / (2.0 * edge_scale * edge_scale))
                  : 1.0;
          if (agent[0] != agent[1]) w *= cross;
          const Points out = LaplacianRefine(v0, agent, anchors, params);
          EXPECT_LE(MaxDistance(out, TwoNodeClosedForm(v0, e, w, params)), 1e-12)
              << InputToString(v0, agent, anchors, params);
        }
      }
    }
  }
  // Without the cross-agent edge the unanchored node of the other agent does not move at all.
  LaplacianParams params;
  params.cross_agent_factor = 0.0;
  const Points out = LaplacianRefine(v0, {0, 1}, anchors, params);
  EXPECT_EQ(out[1], v0[1]);
}

// edge_scale <= 0 means unit weights, however far apart the nodes are; a Gaussian scale of 10 m
// all but cuts an edge 100 m long (w = exp(-50)).
TEST(GraphLaplacianTest, NonPositiveEdgeScaleGivesUnitWeights) {
  const Points v0 = {Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(100.0, 0.0, 0.0)};
  const std::vector<int> agent = {0, 0};
  const Eigen::Vector3d e(1.0, 2.0, -0.5);
  const Anchors anchors = {{0, v0[0] + e}};
  for (double edge_scale : {0.0, -1.0, -10.0}) {
    LaplacianParams params;
    params.edge_scale = edge_scale;
    const Points out = LaplacianRefine(v0, agent, anchors, params);
    EXPECT_LE(MaxDistance(out, TwoNodeClosedForm(v0, e, 1.0, params)), 1e-12)
        << InputToString(v0, agent, anchors, params);
    EXPECT_GT((out[1] - v0[1]).norm(), 0.1);  // the unit edge drags node 1 along
  }
  LaplacianParams gaussian;
  gaussian.edge_scale = 10.0;
  const Points out = LaplacianRefine(v0, agent, anchors, gaussian);
  EXPECT_LE((out[1] - v0[1]).norm(), 1e-12);

  // Larger random scenes: every non-positive scale gives the same (unit-weight) system.
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Scene s = RandomScene(rng, 12, 30.0, 2);
    const Anchors a = RandomAnchors(rng, s.points, 0.4, 1.0);
    LaplacianParams zero;
    zero.edge_scale = 0.0;
    LaplacianParams negative;
    negative.edge_scale = -5.0;
    EXPECT_LE(MaxDistance(LaplacianRefine(s.points, s.agent, a, zero),
                          LaplacianRefine(s.points, s.agent, a, negative)),
              1e-12)
        << InputToString(s.points, s.agent, a, zero);
  }
}

// The Laplacian rows of the system: the output zeroes the gradient of the header's objective
// when L is built row by row from delta_i = sum_j w_ij (v_i - v_j), for unit and Gaussian
// weights and for any cross_agent_factor. A reference that ignores cross_agent_factor does not
// fit, so the check can fail.
TEST(GraphLaplacianTest, SolutionZeroesGradientOfPerNodeLaplacianObjective) {
  std::mt19937 rng(23);
  std::uniform_int_distribution<int> size(2, 25);
  int wrong_reference_rejected = 0;
  for (double edge_scale : {0.0, 10.0, 4.0}) {
    for (double cross : {1.0, 0.4, 0.0}) {
      for (double a : {0.5, 1.0, 20.0}) {
        for (int trial = 0; trial < 8; ++trial) {
          const Scene s = RandomScene(rng, size(rng), 20.0, 2);
          const Anchors anchors = RandomAnchors(rng, s.points, 0.5, 2.0);
          LaplacianParams params;
          params.edge_scale = edge_scale;
          params.cross_agent_factor = cross;
          params.anchor_weight = a;
          const Points out = LaplacianRefine(s.points, s.agent, anchors, params);
          const Points g = RefGradient(s.points, s.agent, anchors, params, out);
          // Scale of the gradient's terms: anchor pull a^2 |c - v0| <= a^2 * 2 sqrt(3).
          const double scale = a * a * 2.0 * std::sqrt(3.0) + 1.0;
          double worst = 0.0;
          for (const Eigen::Vector3d& gi : g) worst = std::max(worst, gi.norm());
          EXPECT_LE(worst, 1e-10 * scale) << InputToString(s.points, s.agent, anchors, params);

          if (cross != 1.0 && !anchors.empty()) {
            LaplacianParams ignore_cross = params;
            ignore_cross.cross_agent_factor = 1.0;
            const Points g_wrong = RefGradient(s.points, s.agent, anchors, ignore_cross, out);
            double worst_wrong = 0.0;
            for (const Eigen::Vector3d& gi : g_wrong)
              worst_wrong = std::max(worst_wrong, gi.norm());
            if (worst_wrong > 1e-6 * scale) ++wrong_reference_rejected;
          }
        }
      }
    }
  }
  EXPECT_GT(wrong_reference_rejected, 50);
}

// With every node anchored, E = v - c = (L^2 + (a^2 + r^2) I)^-1 (L^2 + r^2 I) (v0 - c), whose
// eigenvalues are at most (lambda_max + r^2) / a^2 with lambda_max(L^2) <= (2 (n - 1))^2 for
// weights <= 1: the output reaches the anchors as 1 / a^2.
TEST(GraphLaplacianTest, AllNodesAnchoredWithLargeWeightGoToAnchors) {
  std::mt19937 rng(31);
  std::uniform_int_distribution<int> size(1, 20);
  for (double edge_scale : {0.0, 10.0}) {
    for (int trial = 0; trial < 20; ++trial) {
      const Scene s = RandomScene(rng, size(rng), 25.0, 2);
      const Anchors anchors = RandomAnchors(rng, s.points, 1.0, 2.0);
      Points targets;
      for (const LaplacianAnchor& anchor : anchors) targets.push_back(anchor.target);
      double e0 = 0.0;  // Frobenius norm of v0 - c
      for (std::size_t i = 0; i < s.points.size(); ++i) {
        e0 += (s.points[i] - targets[i]).squaredNorm();
      }
      e0 = std::sqrt(e0);
      const double n = static_cast<double>(s.points.size());
      double previous = 1e300;
      for (double a : {1e2, 1e3, 1e4, 1e5}) {
        LaplacianParams params;
        params.edge_scale = edge_scale;
        params.anchor_weight = a;
        const double r2 = params.regularization * params.regularization;
        const double bound = (4.0 * (n - 1.0) * (n - 1.0) + r2) / (a * a) * e0 + 1e-12;
        const Points out = LaplacianRefine(s.points, s.agent, anchors, params);
        const double err = MaxDistance(out, targets);
        EXPECT_LE(err, bound) << "a = " << a << "\n"
                              << InputToString(s.points, s.agent, anchors, params);
        EXPECT_LE(err, previous) << "a = " << a << "\n"
                                 << InputToString(s.points, s.agent, anchors, params);
        previous = err;
      }
    }
  }
}

TEST(GraphLaplacianTest, TranslationEquivariance) {
  std::mt19937 rng(41);
  std::uniform_int_distribution<int> size(1, 25);
  std::uniform_real_distribution<double> t(-500.0, 500.0);
  for (double edge_scale : {0.0, 10.0}) {
    for (double cross : {1.0, 0.0}) {
      for (int trial = 0; trial < 15; ++trial) {
        const Scene s = RandomScene(rng, size(rng), 20.0, 2);
        const Anchors anchors = RandomAnchors(rng, s.points, 0.4, 2.0);
        const Eigen::Vector3d shift(t(rng), t(rng), t(rng));
        Scene moved = s;
        for (Eigen::Vector3d& p : moved.points) p += shift;
        Anchors moved_anchors = anchors;
        for (LaplacianAnchor& a : moved_anchors) a.target += shift;
        LaplacianParams params;
        params.edge_scale = edge_scale;
        params.cross_agent_factor = cross;
        Points expected = LaplacianRefine(s.points, s.agent, anchors, params);
        for (Eigen::Vector3d& p : expected) p += shift;
        const Points out = LaplacianRefine(moved.points, moved.agent, moved_anchors, params);
        EXPECT_LE(MaxDistance(out, expected), 1e-9)
            << "shift " << VecToString(shift) << "\n"
            << InputToString(s.points, s.agent, anchors, params);
      }
    }
  }
}

// Two agents see the same 6 objects; agent 1 is off by a common offset (a pose error) plus small
// noise. Objects 0..2 are matched; both detections of a matched pair are anchored at the pair's
// mean. Nodes 0..5 are agent 0 (the truth), nodes 6..11 agent 1.
struct OffsetScene {
  Points truth;
  Points points;
  std::vector<int> agent;
  Anchors anchors;
};

constexpr int kObjects = 6;
constexpr int kMatched = 3;

OffsetScene MakeOffsetScene(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-15.0, 15.0);
  std::normal_distribution<double> noise(0.0, 0.05);
  const Eigen::Vector3d offset(0.8, 0.0, -0.5);
  OffsetScene s;
  for (int k = 0; k < kObjects; ++k) s.truth.emplace_back(u(rng), u(rng), 0.1 * u(rng));
  for (int k = 0; k < kObjects; ++k) {
    s.points.push_back(s.truth[k]);
    s.agent.push_back(0);
  }
  for (int k = 0; k < kObjects; ++k) {
    s.points.push_back(s.truth[k] + offset + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    s.agent.push_back(1);
  }
  for (int k = 0; k < kMatched; ++k) {
    const Eigen::Vector3d mean = 0.5 * (s.points[k] + s.points[kObjects + k]);
    s.anchors.push_back({k, mean});
    s.anchors.push_back({kObjects + k, mean});
  }
  return s;
}

// Mean distance to the truth of agent `a`'s boxes of objects [first, last).
double MeanError(const OffsetScene& s, const Points& v, int a, int first, int last) {
  double sum = 0.0;
  for (int k = first; k < last; ++k) sum += (v[a * kObjects + k] - s.truth[k]).norm();
  return sum / (last - first);
}

// What we found, with edge_scale 10 m, anchor_weight 10 and regularization 1e-3 (with the
// default regularization 1 every node is also held at its own position, which damps all of this):
// - cross_agent_factor 0: each agent's subgraph is its own connected component, and translating
//   a component leaves its differential coordinates unchanged, so agent 1's anchors (half-way to
//   the truth) carry the whole of agent 1 with them: its unmatched boxes lose about half of the
//   offset (error ~0.92 m -> ~0.45 m). The price: agent 0's unmatched boxes move half-way toward
//   agent 1 the same way (0 -> ~0.5 m), because its anchors sit at the same means.
// - cross_agent_factor 1: the cross-agent differential coordinates encode the offset itself, and
//   the objective preserves them, so the refinement keeps the two agents' relative placement: the
//   unmatched boxes of agent 1 stay about where they were (no repair), those of agent 0 stay near
//   the truth, and only the anchored nodes move.
// - In between, agent 1's unmatched error grows monotonically with cross_agent_factor.
// So a smaller cross_agent_factor transfers the anchor correction to an agent's other
// detections; with anchors at pair means it splits the offset between the agents.
TEST(GraphLaplacianTest, KnownOffsetRepairedDependsOnCrossAgentFactor) {
  for (unsigned seed = 0; seed < 20; ++seed) {
    const OffsetScene s = MakeOffsetScene(seed);
    const double input_error = MeanError(s, s.points, 1, kMatched, kObjects);
    SCOPED_TRACE("seed " + std::to_string(seed) + "\n" +
                 InputToString(s.points, s.agent, s.anchors, LaplacianParams{}));
    std::vector<double> unmatched_1;
    for (double cross : {0.0, 0.25, 0.5, 1.0}) {
      LaplacianParams params;
      params.edge_scale = 10.0;
      params.anchor_weight = 10.0;
      params.regularization = 1e-3;  // the weakly regularised regime this test characterises
      params.cross_agent_factor = cross;
      const Points out = LaplacianRefine(s.points, s.agent, s.anchors, params);
      unmatched_1.push_back(MeanError(s, out, 1, kMatched, kObjects));
      // The anchored boxes of agent 1 always move toward the truth.
      EXPECT_LT(MeanError(s, out, 1, 0, kMatched), 0.8 * MeanError(s, s.points, 1, 0, kMatched))
          << "cross " << cross;
      if (cross == 0.0) {
        EXPECT_LT(unmatched_1.back(), 0.65 * input_error);
        EXPECT_GT(MeanError(s, out, 0, kMatched, kObjects), 0.3);  // agent 0 pays half
      }
      if (cross == 1.0) {
        EXPECT_GT(unmatched_1.back(), 0.8 * input_error);  // >= 0.85 over 500 seeds
        EXPECT_LT(MeanError(s, out, 0, kMatched, kObjects), 0.2);
      }
    }
    EXPECT_LT(unmatched_1[1], input_error);  // a weak cross-agent coupling still repairs
    for (std::size_t i = 1; i < unmatched_1.size(); ++i) {
      EXPECT_LT(unmatched_1[i - 1], unmatched_1[i]) << "cross index " << i;
    }
  }
}

// The cross_agent_factor 1 result in closed form: with unit weights and full cross-agent edges,
// L = n I - 1 1^T and L^2 = n L. When the anchor shifts sum to zero (pairs anchored at their
// mean), u = the anchor nodes' own shifts, zero elsewhere, zeroes the gradient on every unanchored
// row: n (n u_i - sum u) = 0. So the unmatched nodes do not move at all.
TEST(GraphLaplacianTest, UnitWeightsFullCouplingKeepUnmatchedNodesWhenShiftsCancel) {
  for (unsigned seed = 0; seed < 10; ++seed) {
    const OffsetScene s = MakeOffsetScene(seed);
    for (double a : {1.0, 10.0}) {
      LaplacianParams params;
      params.edge_scale = 0.0;
      params.cross_agent_factor = 1.0;
      params.anchor_weight = a;
      const Points out = LaplacianRefine(s.points, s.agent, s.anchors, params);
      for (int a_id = 0; a_id < 2; ++a_id) {
        for (int k = kMatched; k < kObjects; ++k) {
          const int i = a_id * kObjects + k;
          EXPECT_LE((out[i] - s.points[i]).norm(), 1e-9)
              << "node " << i << "\n"
              << InputToString(s.points, s.agent, s.anchors, params);
        }
      }
    }
  }
}

// anchor_weight sets how far the anchored nodes get against the Laplacian term, whose normal
// matrix L^T L grows like (node degree)^2: with full cross-agent coupling the anchored nodes'
// distance to their targets shrinks monotonically with the weight, and at the default weight 1
// they cover well under half of the way.
TEST(GraphLaplacianTest, AnchorWeightPullsAnchoredNodesToTargets) {
  for (unsigned seed = 0; seed < 10; ++seed) {
    const OffsetScene s = MakeOffsetScene(seed);
    double initial = 0.0;
    for (const LaplacianAnchor& a : s.anchors) {
      initial = std::max(initial, (s.points[a.node] - a.target).norm());
    }
    double previous = initial;
    for (double a : {0.5, 1.0, 2.0, 5.0, 10.0, 100.0, 1000.0}) {
      LaplacianParams params;
      params.anchor_weight = a;
      const Points out = LaplacianRefine(s.points, s.agent, s.anchors, params);
      double residual = 0.0;
      for (const LaplacianAnchor& anchor : s.anchors) {
        residual = std::max(residual, (out[anchor.node] - anchor.target).norm());
      }
      SCOPED_TRACE("seed " + std::to_string(seed) + " anchor_weight " + std::to_string(a));
      EXPECT_LT(residual, previous);
      if (a == 1.0) {
        EXPECT_GT(residual, 0.5 * initial);
      }
      if (a == 1000.0) {
        EXPECT_LT(residual, 1e-3 * initial);
      }
      previous = residual;
    }
  }
}

TEST(GraphLaplacianDeathTest, ViolatedPreconditionsAbort) {
  const Points v0 = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()};
  const Anchors out_of_range = {{2, Eigen::Vector3d::Zero()}};
  const Anchors twice = {{0, Eigen::Vector3d::Zero()}, {0, Eigen::Vector3d::Ones()}};
  EXPECT_DEATH(LaplacianRefine(v0, {0}, {}, LaplacianParams{}), "CDKF_CHECK");
  EXPECT_DEATH(LaplacianRefine(v0, {0, 1}, out_of_range, LaplacianParams{}), "CDKF_CHECK");
  EXPECT_DEATH(LaplacianRefine(v0, {0, 1}, twice, LaplacianParams{}), "CDKF_CHECK");
}

}  // namespace
}  // namespace cdkf
