// The allocation-free paths of the pipeline give the bits of the plain ones: prepared boxes
// against the Box3D overlap functions, every workspace-taking overload against a fresh call (the
// workspace reused across problems of changing sizes, as a pipeline reuses it frame after
// frame), and the learned filter's batched steps against the public forward passes. On failure
// the case (seed, index, sizes) is printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <span>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "box_format.h"
#include "cdkf/assoc/hungarian.h"
#include "cdkf/assoc/sparse_assignment.h"
#include "cdkf/cluster/dbscan.h"
#include "cdkf/filter/learned_kf.h"
#include "cdkf/fusion/graph_laplacian.h"
#include "cdkf/geometry/ciou.h"
#include "cdkf/geometry/iou.h"
#include "cdkf/smoothing/haar_wavelet.h"

namespace cdkf {
namespace {

using testing::BoxToString;

// Cars scattered over a few tens of metres, often overlapping; some pairs identical or turned
// by pi, some with a zero size.
std::vector<Box3D> RandomBoxes(std::mt19937* rng, int n) {
  std::uniform_real_distribution<double> pos(-15, 15), yaw(-std::numbers::pi, std::numbers::pi),
      len(3.5, 5.0), wid(1.6, 2.1), hgt(1.4, 1.9), jitter(-0.5, 0.5), pick(0, 1);
  std::vector<Box3D> boxes;
  for (int i = 0; i < n; ++i) {
    const double p = pick(*rng);
    if (!boxes.empty() && p < 0.15) {
      boxes.push_back(boxes.back());  // identical
    } else if (!boxes.empty() && p < 0.25) {
      Box3D b = boxes.back();
      b.yaw = WrapAngleAb3dmot(b.yaw + std::numbers::pi);
      boxes.push_back(b);
    } else if (!boxes.empty() && p < 0.6) {
      Box3D b = boxes.back();  // a second detection of the same car
      b.x += jitter(*rng);
      b.z += jitter(*rng);
      b.yaw += 0.2 * jitter(*rng);
      b.l += 0.2 * jitter(*rng);
      boxes.push_back(b);
    } else {
      boxes.push_back(
          {pos(*rng), jitter(*rng), pos(*rng), len(*rng), wid(*rng), hgt(*rng), yaw(*rng)});
    }
    if (p > 0.97) boxes.back().w = 0.0;  // degenerate
  }
  return boxes;
}

// AB3DMOT's 3D GIoU from the public pieces, as Giou3d computed it before it was written on
// prepared boxes (footprints whose circumscribed circles are apart are not clipped: their
// intersection is 0, which clipping a degenerate footprint need not give exactly).
double GiouFromParts(const Box3D& a, const Box3D& b) {
  if (a == b && Volume(a) > 0.0) return 1.0;
  auto ratio = [](double num, double den) {
    if (!(den > GeometryTolerances::kMinMeasure) || !std::isfinite(num)) return 0.0;
    const double r = num / den;
    return std::isfinite(r) ? r : 0.0;
  };
  const double vertical = VerticalOverlap(a, b);
  const double r = 0.5 * std::hypot(a.l, a.w) + 0.5 * std::hypot(b.l, b.w);
  const double dx = a.x - b.x, dz = a.z - b.z;
  const bool apart = dx * dx + dz * dz > r * r * (1 + 1e-9);
  const double inter =
      (vertical > 0.0 && !apart ? FootprintIntersectionArea(a, b) : 0.0) * vertical;
  const double uni = Volume(a) + Volume(b) - inter;
  const double iou = std::clamp(ratio(inter, uni), 0.0, 1.0);
  std::vector<Eigen::Vector2d> corners;
  for (const Box3D* box : {&a, &b})
    for (const Eigen::Vector2d& c : FootprintCcw(*box)) corners.push_back(c);
  const double hull = ConvexHullArea(corners) * VerticalHull(a, b);
  return iou - std::clamp(ratio(hull - uni, hull), 0.0, 1.0);
}

TEST(PreparedBoxTest, OverlapsEqualTheBoxFunctionsBitForBit) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    const std::vector<Box3D> boxes = RandomBoxes(&rng, 40);
    std::vector<PreparedBox> prepared(boxes.begin(), boxes.end());
    for (size_t i = 0; i < boxes.size(); ++i) {
      const auto corners = FootprintCcw(boxes[i]);
      for (int k = 0; k < 4; ++k) ASSERT_EQ(prepared[i].footprint[k], corners[k]);
      ASSERT_EQ(prepared[i].volume, Volume(boxes[i]));
      for (size_t j = 0; j < boxes.size(); ++j) {
        ASSERT_EQ(Iou3d(prepared[i], prepared[j]), Iou3d(boxes[i], boxes[j]))
            << "seed " << seed << " " << BoxToString(boxes[i]) << " " << BoxToString(boxes[j]);
        ASSERT_EQ(Ciou3d(prepared[i], prepared[j]), Ciou3d(boxes[i], boxes[j]))
            << "seed " << seed << " " << BoxToString(boxes[i]) << " " << BoxToString(boxes[j]);
        ASSERT_EQ(Giou3d(prepared[i], prepared[j]), Giou3d(boxes[i], boxes[j]))
            << "seed " << seed << " " << BoxToString(boxes[i]) << " " << BoxToString(boxes[j]);
        // Giou3d on boxes prepares them, so the line above holds by construction; this one
        // checks the prepared arithmetic against GIoU assembled from the public pieces.
        ASSERT_EQ(Giou3d(prepared[i], prepared[j]), GiouFromParts(boxes[i], boxes[j]))
            << "seed " << seed << " " << BoxToString(boxes[i]) << " " << BoxToString(boxes[j]);
      }
    }
  }
}

TEST(PreparedBoxTest, NonFiniteFieldsGiveTheSameValues) {
  const double nan = std::nan("");
  const double inf = HUGE_VAL;
  const Box3D a{1, 0, 2, 4, 2, 1.5, 0.3};
  for (const Box3D& b : {Box3D{nan, 0, 2, 4, 2, 1.5, 0.3}, Box3D{1, 0, inf, 4, 2, 1.5, 0.3},
                         Box3D{1, 0, 2, nan, 2, 1.5, 0.3}, Box3D{0, 0, 0, 0, 0, 0, 0}}) {
    const double want = Ciou3d(a, b);
    const double got = Ciou3d(PreparedBox(a), PreparedBox(b));
    EXPECT_TRUE(got == want || (std::isnan(got) && std::isnan(want))) << BoxToString(b);
    for (const auto& [p, q] : {std::pair{a, b}, std::pair{b, a}, std::pair{b, b}}) {
      const double want_g = Giou3d(p, q);
      const double got_g = Giou3d(PreparedBox(p), PreparedBox(q));
      EXPECT_TRUE(got_g == want_g || (std::isnan(got_g) && std::isnan(want_g)))
          << BoxToString(p) << " " << BoxToString(q);
    }
  }
}

TEST(CiouCandidatesTest, PreparedBoxesGiveTheSamePairs) {
  std::vector<CandidatePair> pairs;  // reused across the cases
  for (unsigned seed = 1; seed <= 10; ++seed) {
    std::mt19937 rng(seed);
    const std::vector<Box3D> rows = RandomBoxes(&rng, 10 + 3 * static_cast<int>(seed));
    const std::vector<Box3D> cols = RandomBoxes(&rng, 25 - static_cast<int>(seed));
    for (double threshold : {0.0, -0.2, -0.9, -1.5}) {
      for (bool float_affinity : {false, true}) {
        const std::vector<CandidatePair> want =
            CiouCandidates(rows, cols, threshold, float_affinity);
        CiouCandidates(std::vector<PreparedBox>(rows.begin(), rows.end()),
                       std::vector<PreparedBox>(cols.begin(), cols.end()), threshold,
                       float_affinity, &pairs);
        ASSERT_EQ(pairs.size(), want.size()) << "seed " << seed << " threshold " << threshold;
        for (size_t k = 0; k < want.size(); ++k) {
          EXPECT_EQ(pairs[k].row, want[k].row);
          EXPECT_EQ(pairs[k].col, want[k].col);
          EXPECT_EQ(pairs[k].cost, want[k].cost);
        }
      }
    }
  }
}

TEST(WorkspaceTest, ReusedHungarianWorkspaceGivesFreshResults) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> size(1, 9);
  HungarianWorkspace ws;
  std::vector<Assignment> got;
  for (int k = 0; k < 200; ++k) {
    Eigen::MatrixXd cost(size(rng), size(rng));  // wide, square and tall
    for (Eigen::Index i = 0; i < cost.size(); ++i) cost(i) = std::round(4 * u(rng)) / 4;  // ties
    LinearSumAssignment(cost, &ws, &got);
    EXPECT_EQ(got, LinearSumAssignment(cost)) << "case " << k << "\n" << cost;
  }
}

TEST(WorkspaceTest, ReusedSparseAssignmentWorkspaceGivesFreshResults) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 0);
  std::uniform_int_distribution<int> size(1, 12);
  SparseAssignmentWorkspace ws;
  std::vector<Assignment> got;
  for (int k = 0; k < 200; ++k) {
    const int rows = size(rng), cols = size(rng);
    std::vector<CandidatePair> pairs;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        if (u(rng) < -0.7) pairs.push_back({r, c, std::round(8 * u(rng)) / 8});
    for (double missing : {std::nan(""), 1.0}) {
      SparseAssignment(rows, cols, pairs, missing, &ws, &got);
      EXPECT_EQ(got, SparseAssignment(rows, cols, pairs, missing))
          << "case " << k << " rows " << rows << " cols " << cols;
    }
  }
}

// The workspaces are move-only: a moved-to workspace keeps working, and a moved-from one can be
// used again (it makes new buffers on its next call). SparseAssignmentWorkspace holds a
// HungarianWorkspace, so the nested buffers move with it.
TEST(WorkspaceTest, MovedWorkspacesGiveFreshResults) {
  static_assert(!std::is_copy_constructible_v<SparseAssignmentWorkspace>);
  static_assert(std::is_nothrow_move_constructible_v<SparseAssignmentWorkspace>);
  static_assert(std::is_nothrow_move_assignable_v<HungarianWorkspace>);
  const Eigen::MatrixXd cost = (Eigen::MatrixXd(2, 3) << 3, 1, 2, 1, 3, 2).finished();
  const std::vector<CandidatePair> pairs = {{0, 1, -0.5}, {1, 0, -0.25}, {1, 1, -0.75}};
  HungarianWorkspace h;
  SparseAssignmentWorkspace s;
  std::vector<Assignment> got;
  LinearSumAssignment(cost, &h, &got);
  SparseAssignment(2, 2, pairs, 1.0, &s, &got);
  HungarianWorkspace h2(std::move(h));
  SparseAssignmentWorkspace s2;
  s2 = std::move(s);
  for (HungarianWorkspace* ws : {&h, &h2}) {
    LinearSumAssignment(cost, ws, &got);
    EXPECT_EQ(got, LinearSumAssignment(cost));
  }
  for (SparseAssignmentWorkspace* ws : {&s, &s2}) {
    SparseAssignment(2, 2, pairs, 1.0, ws, &got);
    EXPECT_EQ(got, SparseAssignment(2, 2, pairs, 1.0));
  }
}

std::vector<Eigen::Vector3d> RandomPoints(std::mt19937* rng, int n, double spread) {
  std::uniform_real_distribution<double> u(-spread, spread);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) points.emplace_back(u(*rng), 0.1 * u(*rng), u(*rng));
  return points;
}

TEST(WorkspaceTest, ReusedLaplacianWorkspaceGivesFreshResults) {
  std::mt19937 rng(3);
  LaplacianWorkspace ws;
  std::vector<Eigen::Vector3d> got;
  for (int k = 0; k < 60; ++k) {
    const int n = 1 + (k * 7) % 45;
    // Spread up to 150 m: with min_edge_weight the graph often falls apart into components
    // (some without anchors), which takes the component path.
    const std::vector<Eigen::Vector3d> points = RandomPoints(&rng, n, 10.0 + 3.0 * (k % 50));
    std::vector<int> agent(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) agent[static_cast<size_t>(i)] = i % 2;
    std::vector<LaplacianAnchor> anchors;
    for (int i = 0; i < n; i += 3)
      anchors.push_back({i, points[static_cast<size_t>(i)] + Eigen::Vector3d(0.3, 0.0, -0.2)});
    for (double min_edge : {0.0, 1e-6, 0.05}) {
      LaplacianParams params;
      params.min_edge_weight = min_edge;
      LaplacianRefine(points, agent, anchors, params, &ws, &got);
      const std::vector<Eigen::Vector3d> want = LaplacianRefine(points, agent, anchors, params);
      ASSERT_EQ(got.size(), want.size());
      for (size_t i = 0; i < want.size(); ++i)
        EXPECT_EQ(got[i], want[i]) << "case " << k << " n " << n << " min_edge " << min_edge;
    }
  }
}

TEST(WorkspaceTest, SparsifiedLaplacianKeepsUnanchoredComponentsInPlace) {
  // Two clusters 200 m apart: with min_edge_weight 1e-6 (edges cut beyond ~53 m) they are two
  // components, and the one without an anchor keeps its positions exactly.
  std::vector<Eigen::Vector3d> points = {{0, 0, 0}, {3, 0, 1}, {200, 0, 0}, {202, 0, 2}};
  const std::vector<int> agent = {0, 1, 0, 1};
  const std::vector<LaplacianAnchor> anchors = {{0, {0.5, 0, 0}}, {1, {2.5, 0, 1}}};
  LaplacianParams params;
  params.min_edge_weight = 1e-6;
  LaplacianWorkspace ws;
  std::vector<Eigen::Vector3d> got;
  LaplacianRefine(points, agent, anchors, params, &ws, &got);
  EXPECT_EQ(got[2], points[2]);
  EXPECT_EQ(got[3], points[3]);
  EXPECT_NE(got[0], points[0]);
}

TEST(WorkspaceTest, ReusedDbscanWorkspaceGivesFreshResults) {
  std::mt19937 rng(11);
  DbscanWorkspace ws;
  std::vector<int> got;
  for (int k = 0; k < 60; ++k) {
    const int n = (k * 13) % 90;  // both the all-pairs and the grid path
    std::vector<Eigen::Vector3d> points = RandomPoints(&rng, n, 4.0 + k % 7);
    if (n > 3) points[1] = points[0];  // a coincident pair
    if (n > 5 && k % 5 == 0) points[4].x() = std::nan("");
    for (int min_points : {1, 2, 3}) {
      for (double eps : {0.0, 1.0, 2.5}) {
        Dbscan(points, eps, min_points, &ws, &got);
        EXPECT_EQ(got, Dbscan(points, eps, min_points))
            << "case " << k << " n " << n << " eps " << eps << " min_points " << min_points;
      }
    }
  }
}

TEST(WorkspaceTest, HaarDenoiseLastOnAViewEqualsTheFullTransform) {
  std::mt19937 rng(21);
  std::normal_distribution<double> noise(0, 0.2);
  for (size_t n = 1; n <= 40; ++n) {
    for (int levels : {1, 2, 3, 4}) {
      for (double alpha : {0.0, 0.25, 1.0}) {
        std::vector<double> x(n);
        for (size_t i = 0; i < n; ++i) x[i] = 0.05 * static_cast<double>(i) + noise(rng);
        if (n > 6) x[3] = -x[2];  // equal magnitudes: ties in the medians
        if (n > 6) x[5] = x[4];
        const double want = HaarDenoise(x, levels, alpha).back();
        EXPECT_EQ(HaarDenoiseLast(std::span<const double>(x), levels, alpha), want)
            << "n " << n << " levels " << levels << " alpha " << alpha;
      }
    }
  }
}

}  // namespace

namespace filter {
namespace {

LearnedKfWeights RandomWeights(unsigned seed) {
  LearnedKfWeights w = LearnedKfWeights::Zero();
  std::srand(seed);  // Eigen's setRandom draws from std::rand
  for (Eigen::MatrixXf* m : {&w.w1, &w.w2, &w.w3, &w.w_ih, &w.w_hh, &w.w_out}) {
    m->setRandom();
    *m *= 0.5f;
  }
  for (Eigen::VectorXf* v : {&w.b1, &w.b2, &w.b3, &w.b_ih, &w.b_hh, &w.b_out}) {
    v->setRandom();
    *v *= 0.2f;
  }
  return w;
}

State RandomCar(std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-20, 20), yaw(-3, 3);
  State s;
  s << u(*rng), -1.0, u(*rng), yaw(*rng), 4.5, 1.9, 1.6;
  return s;
}

// Tracks appear, move, are missed and vanish; the batched steps with one workspace over all
// frames equal the forward passes of the public functions and the steps with fresh workspaces.
TEST(LearnedKfWorkspaceTest, BatchedStepsEqualThePublicForwardPasses) {
  const LearnedKfWeights w = RandomWeights(7);
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> step(-0.5, 0.5), pick(0, 1);
  std::vector<LearnedTrackState> tracks, fresh;
  LearnedKfWorkspace ws;
  for (int frame = 0; frame < 60; ++frame) {
    while (tracks.size() < static_cast<size_t>(1 + frame % 23)) {
      tracks.push_back(LearnedTrackState::Start(RandomCar(&rng)));
      fresh.push_back(tracks.back());
    }
    if (frame % 7 == 6) {  // some tracks end
      tracks.resize(tracks.size() / 2);
      fresh.resize(fresh.size() / 2);
    }
    const int n = static_cast<int>(tracks.size());
    std::vector<LearnedTrackState*> ts, fs;
    for (int i = 0; i < n; ++i) {
      ts.push_back(&tracks[i]);
      fs.push_back(&fresh[i]);
    }
    // Predict: the residual MLP's output, from ResidualForward on the same features.
    Eigen::MatrixXf x(kResidualIn, n);
    for (int c = 0; c < n; ++c) x.col(c) = ResidualFeatures(tracks[c]);
    const Eigen::MatrixXf dx = ResidualForward(w, x);
    std::vector<State> priors, fresh_priors;
    PredictBatch(w, ts, &priors, &ws);
    PredictBatch(w, fs, &fresh_priors);
    for (int c = 0; c < n; ++c) {
      ASSERT_EQ(priors[c], fresh_priors[c]) << "frame " << frame << " track " << c;
      State want = tracks[c].posterior();
      const State v = MeanVelocity(tracks[c]);
      for (int i = 0; i < kStateDim; ++i)
        want[i] += tracks[c].beta * (v[i] + dx(i, c) * kFeatureScale[i]);
      want[kYaw] = WrapAngleAb3dmot(std::remainder(want[kYaw], 2 * std::numbers::pi));
      ASSERT_EQ(priors[c], want) << "frame " << frame << " track " << c;
    }
    // Update: most tracks measured near their prior, some missed.
    std::vector<State> z(static_cast<size_t>(n));
    std::vector<const State*> meas(static_cast<size_t>(n), nullptr);
    for (int c = 0; c < n; ++c) {
      if (pick(rng) < 0.2) continue;
      z[c] = priors[c];
      for (int i = 0; i < 3; ++i) z[c][i] += step(rng);
      meas[c] = &z[c];
    }
    UpdateBatch(w, ts, meas, &ws);
    UpdateBatch(w, fs, meas);
    for (int c = 0; c < n; ++c) {
      ASSERT_EQ(tracks[c].posteriors, fresh[c].posteriors) << "frame " << frame << " track " << c;
      ASSERT_EQ(tracks[c].gru, fresh[c].gru) << "frame " << frame << " track " << c;
    }
  }
}

TEST(LearnedKfWorkspaceTest, GainsEqualGainForward) {
  const LearnedKfWeights w = RandomWeights(3);
  std::mt19937 rng(4);
  for (int n : {1, 2, 3, 5, 8, 17, 40}) {
    std::vector<LearnedTrackState> tracks;
    for (int i = 0; i < n; ++i) {
      tracks.push_back(LearnedTrackState::Start(RandomCar(&rng)));
      tracks.back().gru.setRandom();
    }
    std::vector<LearnedTrackState*> ts;
    for (auto& t : tracks) ts.push_back(&t);
    std::vector<State> priors;
    LearnedKfWorkspace ws;
    PredictBatch(w, ts, &priors, &ws);
    std::vector<State> z(priors);
    std::vector<const State*> meas;
    for (int c = 0; c < n; ++c) {
      z[c][kX] += 0.3;
      meas.push_back(&z[c]);
    }
    // The gains of GainForward on the same features and hidden state.
    Eigen::MatrixXf x(kGainIn, n), hidden(kGruHidden, n);
    std::vector<State> innovation(static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) {
      innovation[c] = WrapDiff(z[c] - tracks[c].last_prior);
      x.col(c) = GainFeatures(tracks[c], innovation[c]);
      hidden.col(c) = tracks[c].gru;
    }
    const Eigen::MatrixXf g = GainForward(w, x, &hidden);
    UpdateBatch(w, ts, meas, &ws);
    for (int c = 0; c < n; ++c) {
      State want = tracks[c].last_prior;
      for (int i = 0; i < kStateDim; ++i) want[i] += g(i, c) * innovation[c][i];
      want[kYaw] = WrapAngleAb3dmot(std::remainder(want[kYaw], 2 * std::numbers::pi));
      EXPECT_EQ(tracks[c].posterior(), want) << "n " << n << " track " << c;
      EXPECT_EQ(tracks[c].gru, hidden.col(c)) << "n " << n << " track " << c;
    }
  }
}

}  // namespace
}  // namespace filter
}  // namespace cdkf
