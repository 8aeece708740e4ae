// Behaviour of the AB3DMOT baseline tracker on small hand-made scenes. Its match with the
// original on real data is tested in tests/conformance.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <numbers>
#include <random>

#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::tracker {
namespace {

constexpr double kPi = std::numbers::pi;

Detection Car(double x, double z, double yaw = 0.0, double score = 0.8) {
  Detection d;
  d.box = Box3D{x, -1.0, z, 4.0, 2.0, 1.5, yaw};
  d.score = score;
  return d;
}

std::vector<int> Ids(const std::vector<TrackOutput>& out) {
  std::vector<int> ids;
  for (const auto& t : out) ids.push_back(t.id);
  return ids;
}

TEST(Ab3dmotTrackerTest, ConstantVelocityObjectKeepsOneIdAndConverges) {
  Ab3dmotTracker trk(Ab3dmotPreset());
  std::vector<TrackOutput> out;
  for (int f = 0; f < 30; ++f) {
    out = trk.Step({Car(10.0 + 1.0 * f, 5.0)});
    ASSERT_EQ(Ids(out), std::vector<int>{1}) << "frame " << f;
  }
  EXPECT_NEAR(out[0].box.x, 39.0, 0.05);
  EXPECT_NEAR(out[0].box.z, 5.0, 1e-6);
  EXPECT_EQ(trk.next_id(), 2);
}

TEST(Ab3dmotTrackerTest, FirstFramesOutputNewTracksAndCoastOneFrame) {
  Ab3dmotTracker trk(Ab3dmotPreset());
  // Frame counter 1 <= min_hits: a fresh track is output at once.
  EXPECT_EQ(Ids(trk.Step({Car(0, 0)})), std::vector<int>{1});
  // No detection: time_since_update 1 < max_age 2 and frame counter 2 <= 3: output (predicted).
  EXPECT_EQ(Ids(trk.Step({})), std::vector<int>{1});
  // time_since_update 2 >= max_age: not output, and deleted.
  EXPECT_TRUE(trk.Step({}).empty());
  EXPECT_EQ(trk.num_tracks(), 0);
}

TEST(Ab3dmotTrackerTest, LateTrackNeedsMinHitsBeforeOutput) {
  Ab3dmotTracker trk(Ab3dmotPreset());
  for (int f = 0; f < 5; ++f) trk.Step({});
  EXPECT_TRUE(trk.Step({Car(0, 0)}).empty());                    // hits 1
  EXPECT_TRUE(trk.Step({Car(0.5, 0)}).empty());                  // hits 2
  EXPECT_EQ(Ids(trk.Step({Car(1.0, 0)})), std::vector<int>{1});  // hits 3
}

TEST(Ab3dmotTrackerTest, BirthOrderFollowsDetectionOrderAndOutputIsNewestFirst) {
  Ab3dmotTracker trk(Ab3dmotPreset(), 100);
  const auto out = trk.Step({Car(0, 0), Car(20, 0), Car(40, 0)});
  EXPECT_EQ(Ids(out), (std::vector<int>{102, 101, 100}));
  EXPECT_EQ(out[2].box.x, 0.0);
  EXPECT_EQ(trk.next_id(), 103);
}

TEST(Ab3dmotTrackerTest, OutputCarriesLastMatchedDetectionInfo) {
  Ab3dmotTracker trk(Ab3dmotPreset());
  trk.Step({Car(0, 0, 0, 0.3)});
  const auto out = trk.Step({Car(0.2, 0, 0, 0.9)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].info.score, 0.9);
}

TEST(Ab3dmotTrackerTest, HeadingFlippedByPiIsCorrectedNotANewTrack) {
  Ab3dmotTracker trk(Ab3dmotPreset());
  for (int f = 0; f < 5; ++f) trk.Step({Car(f * 0.5, 0, 0.1)});
  // The detector reports the opposite heading: the same box, so the same track.
  const auto out = trk.Step({Car(2.5, 0, 0.1 + kPi)});
  ASSERT_EQ(Ids(out), std::vector<int>{1});
  // The filter's yaw was turned to agree with the observation to within 90 degrees.
  EXPECT_LT(std::abs(std::remainder(out[0].box.yaw - (0.1 + kPi), 2 * kPi)), 0.2);
  EXPECT_GE(out[0].box.yaw, -kPi);
  EXPECT_LT(out[0].box.yaw, kPi);
}

TEST(Ab3dmotTrackerTest, FarDetectionIsNotAssociated) {
  Ab3dmotTracker trk(Ab3dmotPreset());
  trk.Step({Car(0, 0)});
  // GIoU of boxes 30 m apart is far below -0.2: a new track.
  const auto out = trk.Step({Car(30, 0)});
  EXPECT_EQ(Ids(out), (std::vector<int>{2, 1}));
}

TEST(Ab3dmotTrackerTest, CovarianceStaysSymmetricPositiveDefiniteOver1000Steps) {
  Ab3dmotTracker trk(Ab3dmotPreset());
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.2);
  for (int f = 0; f < 1000; ++f) {
    std::vector<Detection> dets;
    if (f % 7 != 3) dets.push_back(Car(0.3 * f + noise(rng), 2.0 + noise(rng), 0.05 * noise(rng)));
    trk.Step(dets);
    for (const auto& p : trk.Covariances()) {
      ASSERT_TRUE(p.allFinite()) << "frame " << f;
      ASSERT_LT((p - p.transpose()).cwiseAbs().maxCoeff(), 1e-9) << "frame " << f;
      Eigen::SelfAdjointEigenSolver<Ab3dmotTracker::StateMat> es(p);
      ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "frame " << f << "\n" << p;
    }
  }
  EXPECT_EQ(trk.next_id(), 2) << "the object was tracked as one track throughout";
}

// The structured filter against filterpy's dense formulas with explicit F, H and R, on random
// states and covariances like the tracker's (positive definite, velocity variances far larger).
TEST(KalmanFilterTest, StructuredStepsEqualTheDenseProducts) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  KalmanCovariance f = KalmanCovariance::Identity();
  for (int k = 0; k < 3; ++k) f(k, k + 7) = 1;
  Eigen::Matrix<double, 7, 10> h = Eigen::Matrix<double, 7, 10>::Zero();
  h.leftCols<7>().setIdentity();
  KalmanCovariance q = KalmanCovariance::Identity();
  q.bottomRightCorner<3, 3>() *= 0.01;
  const double r = 1.0;
  const Eigen::Matrix<double, 7, 7> rm = Eigen::Matrix<double, 7, 7>::Identity() * r;
  for (int trial = 0; trial < 200; ++trial) {
    KalmanCovariance m;
    for (int i = 0; i < 10; ++i)
      for (int j = 0; j < 10; ++j) m(i, j) = n01(rng);
    KalmanCovariance p = m * m.transpose() + KalmanCovariance::Identity();
    p.bottomRightCorner<3, 3>() *= 100.0 * (1 + trial % 5);
    p = 0.5 * (p + p.transpose()).eval();
    KalmanState x;
    for (int i = 0; i < 10; ++i) x[i] = 10 * n01(rng);
    KalmanMeasurement z;
    for (int i = 0; i < 7; ++i) z[i] = x[i] + n01(rng);

    // Predict: F and F^T only copy and add entries, so the values are the dense ones exactly.
    const KalmanState x_pred = f * x;
    const KalmanCovariance p_pred = f * p * f.transpose() + q;
    KalmanState xs = x;
    KalmanCovariance ps = p;
    KalmanPredictConstantVelocity(q, &xs, &ps);
    ASSERT_EQ(xs, x_pred) << "trial " << trial;
    ASSERT_EQ(ps, p_pred) << "trial " << trial;

    // Update: the gain and the state exactly, the Joseph form to rounding.
    const Eigen::Matrix<double, 7, 7> s = h * p_pred * h.transpose() + rm;
    const Eigen::Matrix<double, 10, 7> k = p_pred * h.transpose() * s.inverse();
    const KalmanState x_upd = x_pred + k * (z - h * x_pred);
    const KalmanCovariance ikh = KalmanCovariance::Identity() - k * h;
    KalmanCovariance p_upd = ikh * p_pred * ikh.transpose() + k * rm * k.transpose();
    p_upd = 0.5 * (p_upd + p_upd.transpose()).eval();
    KalmanUpdateBox(z, r, &xs, &ps);
    const double scale = p_upd.cwiseAbs().maxCoeff();
    EXPECT_LT((xs - x_upd).cwiseAbs().maxCoeff(), 1e-9 * (1 + x_upd.cwiseAbs().maxCoeff()))
        << "trial " << trial;
    EXPECT_LT((ps - p_upd).cwiseAbs().maxCoeff(), 1e-12 * scale) << "trial " << trial;
    EXPECT_EQ(ps, ps.transpose()) << "trial " << trial;
  }
}

// A semi-definite S (no measurement noise, no state uncertainty) takes the LDLT fallback: the
// gain is zero on the certain states, so the state and covariance stay as they were.
TEST(KalmanFilterTest, CertainStateWithoutMeasurementNoiseIsNotMoved) {
  KalmanState x;
  for (int i = 0; i < 10; ++i) x[i] = i + 0.5;
  KalmanCovariance p = KalmanCovariance::Zero();
  KalmanMeasurement z = KalmanMeasurement::Constant(100.0);
  const KalmanState x0 = x;
  KalmanUpdateBox(z, 0.0, &x, &p);
  EXPECT_TRUE(x.allFinite());
  EXPECT_TRUE(p.allFinite());
  EXPECT_EQ(x, x0);
  EXPECT_EQ(p, KalmanCovariance::Zero());
}

TEST(AssociateGiouTest, EmptyInputsAreAllUnmatched) {
  const std::vector<Box3D> boxes = {Car(0, 0).box, Car(5, 0).box};
  AssociationResult a = AssociateGiou(boxes, {}, -0.2);
  EXPECT_TRUE(a.matches.empty());
  EXPECT_EQ(a.unmatched_detections, (std::vector<int>{0, 1}));
  a = AssociateGiou({}, boxes, -0.2);
  EXPECT_EQ(a.unmatched_tracks, (std::vector<int>{0, 1}));
}

TEST(AssociateGiouTest, RejectedPairsAreListedAfterUnassignedDetections) {
  // Detections 0 and 2 are far from the only track; detection 1 sits on it.
  const std::vector<Box3D> dets = {Car(50, 0).box, Car(0, 0).box, Car(90, 0).box};
  const std::vector<Box3D> trks = {Car(0.1, 0).box};
  AssociationResult a = AssociateGiou(dets, trks, -0.2);
  ASSERT_EQ(a.matches.size(), 1u);
  EXPECT_EQ(a.matches[0], std::make_pair(1, 0));
  EXPECT_EQ(a.unmatched_detections, (std::vector<int>{0, 2}));
  // With two far tracks and two far detections, the solver assigns them anyway and the gate
  // rejects them: those come after the unassigned detection, in row order.
  const std::vector<Box3D> trks2 = {Car(-60, 0).box, Car(-90, 0).box};
  a = AssociateGiou(dets, trks2, -0.2);
  EXPECT_TRUE(a.matches.empty());
  ASSERT_EQ(a.unmatched_detections.size(), 3u);
  EXPECT_EQ(a.unmatched_tracks.size(), 2u);
}

}  // namespace
}  // namespace cdkf::tracker
