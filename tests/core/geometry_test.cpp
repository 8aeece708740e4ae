// Tests of the box geometry (box.h) and the overlap measures (iou.h): exact values on identical
// boxes, symmetry, bounds, closed forms, invariance under rigid motion, a Monte-Carlo check of the
// intersection volume, robustness on degenerate input, and the polygon helpers.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "box_format.h"
#include "cdkf/geometry/box.h"
#include "cdkf/geometry/iou.h"
#include "cdkf/status.h"

namespace cdkf {
namespace {

using testing::BoxToString;
using testing::PairToString;

constexpr double kPi = std::numbers::pi;

// Random boxes with centres within a few metres of the origin, so that many pairs overlap.
class BoxSampler {
 public:
  explicit BoxSampler(uint32_t seed) : rng_(seed) {}

  Box3D Next() {
    std::uniform_real_distribution<double> xz(-3.0, 3.0);
    std::uniform_real_distribution<double> y(-1.5, 1.5);
    std::uniform_real_distribution<double> size(0.5, 6.0);
    std::uniform_real_distribution<double> yaw(-kPi, kPi);
    Box3D b;
    b.x = xz(rng_);
    b.y = y(rng_);
    b.z = xz(rng_);
    b.l = size(rng_);
    b.w = size(rng_);
    b.h = size(rng_);
    b.yaw = yaw(rng_);
    return b;
  }

  std::mt19937& rng() { return rng_; }

 private:
  std::mt19937 rng_;
};

// Rotates a point of the (x, z) plane by roty(angle): x' = c x + s z, z' = -s x + c z.
Eigen::Vector2d RotateXz(const Eigen::Vector2d& p, double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  return Eigen::Vector2d(c * p.x() + s * p.y(), -s * p.x() + c * p.y());
}

// Applies the shared rigid motion "rotate about the vertical y axis by `angle`, then translate by
// (dx, dy, dz)" to a box.
Box3D MoveBox(const Box3D& b, double angle, double dx, double dy, double dz) {
  const Eigen::Vector2d centre = RotateXz(Eigen::Vector2d(b.x, b.z), angle);
  Box3D m = b;
  m.x = centre.x() + dx;
  m.y = b.y + dy;
  m.z = centre.y() + dz;
  m.yaw = b.yaw + angle;
  return m;
}

// Point-in-box test written from box.h's definition, independently of the library: the point is
// taken into the box frame with the inverse (transpose) of roty(yaw).
bool PointInBox(const Box3D& b, double px, double py, double pz) {
  const double c = std::cos(b.yaw);
  const double s = std::sin(b.yaw);
  const double dx = px - b.x;
  const double dz = pz - b.z;
  // roty(yaw)^T applied to (dx, dz): local_x = c dx - s dz, local_z = s dx + c dz.
  const double local_x = c * dx - s * dz;
  const double local_z = s * dx + c * dz;
  return std::abs(local_x) <= b.l / 2.0 && std::abs(local_z) <= b.w / 2.0 && py >= b.y - b.h &&
         py <= b.y;
}

std::vector<Eigen::Vector2d> Square(double x0, double y0, double side) {
  return {{x0, y0}, {x0 + side, y0}, {x0 + side, y0 + side}, {x0, y0 + side}};
}

// Collects pairs whose Iou3d, Giou3d or IouBev is off an expected value, so that a systematic
// failure reports a count and a few inputs instead of hundreds of lines.
class DeviationLog {
 public:
  void Check(const Box3D& a, const Box3D& b, double expected, double tolerance) {
    const double values[] = {Iou3d(a, b), Giou3d(a, b), IouBev(a, b)};
    const char* names[] = {"Iou3d", "Giou3d", "IouBev"};
    bool failed = false;
    for (int k = 0; k < 3; ++k) {
      if (!(std::abs(values[k] - expected) <= tolerance)) {
        failed = true;
        if (examples_ < 3) {
          char buf[64];
          std::snprintf(buf, sizeof(buf), " = %.17g", values[k]);
          report_ += std::string(names[k]) + buf + "\n";
        }
      }
    }
    if (!failed) return;
    if (examples_ < 3) report_ += PairToString(a, b) + "\n";
    ++examples_;
    ++failures_;
  }
  int failures() const { return failures_; }
  std::string Report() const { return "first failing pairs:\n" + report_; }

 private:
  int failures_ = 0;
  int examples_ = 0;
  std::string report_;
};

// ---------------------------------------------------------------------------------------------
// Identical boxes.

TEST(IouTest, IdenticalBoxesGiveExactlyOne) {
  const double yaws[] = {0.0, kPi / 2.0, 0.3, -2.9, kPi, -kPi, 1e-12};
  for (double yaw : yaws) {
    const Box3D b{1.5, -0.7, 12.25, 4.2, 1.8, 1.6, yaw};
    EXPECT_EQ(Iou3d(b, b), 1.0) << BoxToString(b);
    EXPECT_EQ(Giou3d(b, b), 1.0) << BoxToString(b);
    EXPECT_EQ(IouBev(b, b), 1.0) << BoxToString(b);
  }
  BoxSampler sampler(11);
  for (int i = 0; i < 200; ++i) {
    const Box3D b = sampler.Next();
    const Box3D copy = b;
    EXPECT_EQ(Iou3d(b, copy), 1.0) << BoxToString(b);
    EXPECT_EQ(Giou3d(b, copy), 1.0) << BoxToString(b);
    EXPECT_EQ(IouBev(b, copy), 1.0) << BoxToString(b);
  }
}

// ---------------------------------------------------------------------------------------------
// Symmetry and bounds on random pairs.

TEST(IouTest, SymmetricOnRandomPairs) {
  BoxSampler sampler(20240611);
  int overlapping = 0;
  for (int i = 0; i < 2000; ++i) {
    const Box3D a = sampler.Next();
    const Box3D b = sampler.Next();
    const double iou_ab = Iou3d(a, b);
    if (iou_ab > 0.0) ++overlapping;
    EXPECT_NEAR(iou_ab, Iou3d(b, a), 1e-12) << PairToString(a, b);
    EXPECT_NEAR(Giou3d(a, b), Giou3d(b, a), 1e-12) << PairToString(a, b);
    EXPECT_NEAR(IouBev(a, b), IouBev(b, a), 1e-12) << PairToString(a, b);
  }
  // The sampler is meant to produce many overlapping pairs; otherwise the test says little.
  EXPECT_GT(overlapping, 500);
}

TEST(IouTest, ValuesWithinBoundsOnRandomPairs) {
  BoxSampler sampler(7);
  for (int i = 0; i < 2000; ++i) {
    const Box3D a = sampler.Next();
    const Box3D b = sampler.Next();
    const double iou = Iou3d(a, b);
    const double giou = Giou3d(a, b);
    const double bev = IouBev(a, b);
    EXPECT_GE(iou, 0.0) << PairToString(a, b);
    EXPECT_LE(iou, 1.0) << PairToString(a, b);
    EXPECT_GE(giou, -1.0) << PairToString(a, b);
    EXPECT_LE(giou, 1.0) << PairToString(a, b);
    EXPECT_LE(giou, iou) << PairToString(a, b);
    EXPECT_GE(bev, 0.0) << PairToString(a, b);
    EXPECT_LE(bev, 1.0) << PairToString(a, b);
  }
}

// ---------------------------------------------------------------------------------------------
// Disjoint boxes.

TEST(IouTest, HorizontallyDisjointBoxesGiveZeroIouAndNegativeGiou) {
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  const Box3D b{10.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  EXPECT_EQ(Iou3d(a, b), 0.0);
  EXPECT_EQ(IouBev(a, b), 0.0);
  EXPECT_LT(Giou3d(a, b), 0.0);
  // Closed form: hull footprint 14 x 2, union 2 * 8, so GIoU = -(28 - 16) / 28.
  EXPECT_NEAR(Giou3d(a, b), -12.0 / 28.0, 1e-12);

  BoxSampler sampler(99);
  for (int i = 0; i < 500; ++i) {
    Box3D p = sampler.Next();
    Box3D q = sampler.Next();
    // Footprints fit in discs of radius <= 6 * sqrt(2) / 2 < 4.25; push q far enough along x.
    q.x = p.x + 9.0 + q.x;
    EXPECT_EQ(Iou3d(p, q), 0.0) << PairToString(p, q);
    EXPECT_EQ(IouBev(p, q), 0.0) << PairToString(p, q);
    EXPECT_LT(Giou3d(p, q), 0.0) << PairToString(p, q);
    EXPECT_GE(Giou3d(p, q), -1.0) << PairToString(p, q);
  }
}

TEST(IouTest, VerticallyDisjointBoxesGiveZeroIou) {
  // Same footprint, vertical spans [-1, 0] and [1, 2].
  const Box3D a{0.5, 0.0, -2.0, 4.0, 2.0, 1.0, 0.3};
  Box3D b = a;
  b.y = 2.0;
  EXPECT_EQ(Iou3d(a, b), 0.0) << PairToString(a, b);
  EXPECT_EQ(VerticalOverlap(a, b), 0.0);
  EXPECT_DOUBLE_EQ(VerticalHull(a, b), 3.0);
  // The footprints coincide, so the BEV IoU is 1 up to rounding.
  EXPECT_NEAR(IouBev(a, b), 1.0, 1e-12) << PairToString(a, b);
  // Hull volume 8 * 3, union 2 * 8: GIoU = -(24 - 16) / 24.
  EXPECT_NEAR(Giou3d(a, b), -1.0 / 3.0, 1e-12) << PairToString(a, b);

  // Touching spans ([-1, 0] and [0, 1]) also give zero.
  Box3D touching = a;
  touching.y = 1.0;
  EXPECT_EQ(Iou3d(a, touching), 0.0) << PairToString(a, touching);

  BoxSampler sampler(5);
  for (int i = 0; i < 500; ++i) {
    const Box3D p = sampler.Next();
    Box3D q = p;
    q.h = sampler.Next().h;
    q.y = p.y + q.h + 0.01;  // q spans [p.y + 0.01, p.y + 0.01 + q.h]
    EXPECT_EQ(Iou3d(p, q), 0.0) << PairToString(p, q);
    EXPECT_LT(Giou3d(p, q), 0.0) << PairToString(p, q);
  }
}

// ---------------------------------------------------------------------------------------------
// Invariance under a shared rigid motion.

TEST(IouTest, MoveBoxMatchesRotyConvention) {
  // The moved box's footprint corners must be the original corners, rotated by roty(angle) and
  // translated; this pins the rotation convention that the invariance test below relies on.
  BoxSampler sampler(3);
  std::uniform_real_distribution<double> angle_dist(-kPi, kPi);
  std::uniform_real_distribution<double> shift(-20.0, 20.0);
  for (int i = 0; i < 200; ++i) {
    const Box3D b = sampler.Next();
    const double angle = angle_dist(sampler.rng());
    const double dx = shift(sampler.rng());
    const double dy = shift(sampler.rng());
    const double dz = shift(sampler.rng());
    const Box3D m = MoveBox(b, angle, dx, dy, dz);
    const auto original = FootprintCcw(b);
    const auto moved = FootprintCcw(m);
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d expected = RotateXz(original[k], angle) + Eigen::Vector2d(dx, dz);
      EXPECT_NEAR(moved[k].x(), expected.x(), 1e-9) << "corner " << k << " angle " << angle << "\n"
                                                    << BoxToString(b);
      EXPECT_NEAR(moved[k].y(), expected.y(), 1e-9) << "corner " << k << " angle " << angle << "\n"
                                                    << BoxToString(b);
    }
  }
}

TEST(IouTest, InvariantUnderSharedRigidMotion) {
  BoxSampler sampler(424242);
  std::uniform_real_distribution<double> angle_dist(-kPi, kPi);
  std::uniform_real_distribution<double> shift(-20.0, 20.0);
  for (int i = 0; i < 1000; ++i) {
    const Box3D a = sampler.Next();
    const Box3D b = sampler.Next();
    const double angle = angle_dist(sampler.rng());
    const double dx = shift(sampler.rng());
    const double dy = shift(sampler.rng());
    const double dz = shift(sampler.rng());
    const Box3D ma = MoveBox(a, angle, dx, dy, dz);
    const Box3D mb = MoveBox(b, angle, dx, dy, dz);
    const std::string context = PairToString(a, b) + "\nangle = " + std::to_string(angle) +
                                " shift = (" + std::to_string(dx) + ", " + std::to_string(dy) +
                                ", " + std::to_string(dz) + ")";
    EXPECT_NEAR(Iou3d(ma, mb), Iou3d(a, b), 1e-9) << context;
    EXPECT_NEAR(Giou3d(ma, mb), Giou3d(a, b), 1e-9) << context;
    EXPECT_NEAR(IouBev(ma, mb), IouBev(a, b), 1e-9) << context;
  }
}

// ---------------------------------------------------------------------------------------------
// Closed forms.

TEST(IouTest, AxisAlignedShiftAlongLengthClosedForm) {
  // 4 x 2 x 1.5 boxes (l along x, w along z), shifted by 1 m along x: footprint overlap 3 x 2 = 6,
  // intersection 6 * 1.5 = 9, union 12 + 12 - 9 = 15, IoU = 3/5. The footprint hull is 5 x 2, so
  // the hull volume 15 equals the union and GIoU = IoU. BEV IoU = 6 / (8 + 8 - 6) = 3/5.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  const Box3D b{1.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  EXPECT_NEAR(FootprintIntersectionArea(a, b), 6.0, 1e-12);
  EXPECT_NEAR(Iou3d(a, b), 0.6, 1e-12);
  EXPECT_NEAR(Giou3d(a, b), 0.6, 1e-12);
  EXPECT_NEAR(IouBev(a, b), 0.6, 1e-12);
}

TEST(IouTest, AxisAlignedShiftAlongWidthClosedForm) {
  // Shift 0.5 m along z: overlap 4 x 1.5 = 6 again, IoU 3/5; hull 4 x 2.5 = 10, GIoU = IoU.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  const Box3D b{0.0, 0.0, 0.5, 4.0, 2.0, 1.5, 0.0};
  EXPECT_NEAR(Iou3d(a, b), 0.6, 1e-12);
  EXPECT_NEAR(Giou3d(a, b), 0.6, 1e-12);
  EXPECT_NEAR(IouBev(a, b), 0.6, 1e-12);
}

TEST(IouTest, HalfHeightOverlapClosedForm) {
  // Same footprint (8 m^2), b lowered by h / 2: vertical overlap 0.75, intersection 6,
  // union 24 - 6 = 18, IoU = 1/3; vertical hull 2.25, hull volume 18 = union, GIoU = IoU.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  const Box3D b{0.0, -0.75, 0.0, 4.0, 2.0, 1.5, 0.0};
  EXPECT_NEAR(Iou3d(a, b), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(Giou3d(a, b), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(IouBev(a, b), 1.0, 1e-12);
}

TEST(IouTest, ShiftedHorizontallyAndVerticallyClosedForm) {
  // 1 m along x and 0.75 m down: intersection 6 * 0.75 = 4.5, union 24 - 4.5 = 19.5,
  // IoU = 3/13; hull 10 * 2.25 = 22.5, GIoU = 3/13 - 3/22.5.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  const Box3D b{1.0, -0.75, 0.0, 4.0, 2.0, 1.5, 0.0};
  EXPECT_NEAR(Iou3d(a, b), 3.0 / 13.0, 1e-12);
  EXPECT_NEAR(Giou3d(a, b), 3.0 / 13.0 - 3.0 / 22.5, 1e-12);
  EXPECT_NEAR(IouBev(a, b), 0.6, 1e-12);
}

TEST(IouTest, DiagonalShiftGiouClosedForm) {
  // Shift by (1, 0.5) in (x, z): overlap 3 x 1.5 = 4.5, union 2 * 8 - 4.5 = 11.5 (per unit
  // height). The hull of two 4 x 2 rectangles offset by (1, 0.5) is the 5 x 2.5 bounding box minus
  // two corner triangles of legs 1 and 0.5: 12.5 - 2 * 0.25 = 12. GIoU = 4.5/11.5 - 0.5/12.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.0, 0.0};
  const Box3D b{1.0, 0.0, 0.5, 4.0, 2.0, 1.0, 0.0};
  EXPECT_NEAR(Iou3d(a, b), 4.5 / 11.5, 1e-12);
  EXPECT_NEAR(IouBev(a, b), 4.5 / 11.5, 1e-12);
  EXPECT_NEAR(Giou3d(a, b), 4.5 / 11.5 - 0.5 / 12.0, 1e-12);
}

TEST(IouTest, RotatedSquareInSquareClosedForm) {
  // A 2 x 2 footprint and the same footprint rotated by 45 degrees about the same centre: the
  // intersection is a regular octagon of inradius 1, area 8 tan(pi / 8) = 8 (sqrt(2) - 1), and
  // the union is 4 + 4 minus that (per unit height).
  const Box3D a{0.0, 0.0, 0.0, 2.0, 2.0, 1.0, 0.0};
  const Box3D b{0.0, 0.0, 0.0, 2.0, 2.0, 1.0, kPi / 4.0};
  const double octagon = 8.0 * (std::sqrt(2.0) - 1.0);
  EXPECT_NEAR(FootprintIntersectionArea(a, b), octagon, 1e-12);
  EXPECT_NEAR(Iou3d(a, b), octagon / (8.0 - octagon), 1e-12);
  EXPECT_NEAR(IouBev(a, b), octagon / (8.0 - octagon), 1e-12);
}

TEST(IouTest, BoxInsideAnotherGivesVolumeRatio) {
  const Box3D big{1.0, 2.0, -3.0, 4.0, 2.0, 2.0, 0.0};  // volume 16, spans y in [0, 2]
  // Axis-aligned inner box, volume 1.
  const Box3D small{1.5, 1.5, -3.2, 1.0, 1.0, 1.0, 0.0};
  EXPECT_NEAR(Iou3d(big, small), 1.0 / 16.0, 1e-12);
  EXPECT_NEAR(Iou3d(small, big), 1.0 / 16.0, 1e-12);
  // The hull is the big box, so GIoU = IoU.
  EXPECT_NEAR(Giou3d(big, small), 1.0 / 16.0, 1e-12);
  EXPECT_NEAR(IouBev(big, small), 1.0 / 8.0, 1e-12);

  // A rotated inner box, 1.2 x 0.8 x 0.5 (volume 0.48): its footprint fits in a disc of radius
  // 0.73 < 1 about its centre, which sits on the big box's axis.
  const double yaws[] = {0.3, -1.1, 2.5, kPi / 2.0};
  for (double yaw : yaws) {
    const Box3D inner{0.5, 1.0, -3.0, 1.2, 0.8, 0.5, yaw};
    EXPECT_NEAR(Iou3d(big, inner), 0.48 / 16.0, 1e-12) << PairToString(big, inner);
    EXPECT_NEAR(Iou3d(inner, big), 0.48 / 16.0, 1e-12) << PairToString(big, inner);
    EXPECT_NEAR(Giou3d(big, inner), 0.48 / 16.0, 1e-12) << PairToString(big, inner);
  }
}

// Regression: AB3DMOT's line-line intersection in the polygon clipper is ill-conditioned when a
// box is compared with the same box turned by pi (what orientation correction produces): corners
// coincide only up to rounding, a vertex can sit a hair outside a clip edge while its neighbour is
// a hair inside, and the crossing point landed far off the polygon (IoU 0.90, 0, or an
// intersection larger than either footprint, hidden by the clamp but visible in GIoU 0.82).
TEST(IouTest, BoxRotatedByPiIsTheSameBox) {
  BoxSampler sampler(31415);
  DeviationLog log;
  for (int i = 0; i < 200; ++i) {
    const Box3D a = sampler.Next();
    Box3D b = a;
    b.yaw = a.yaw + kPi;
    log.Check(a, b, 1.0, 1e-12);
  }
  EXPECT_EQ(log.failures(), 0) << log.Report();
}

// Regression, same cause: boxes equal up to rounding (yaw + 2 pi, yaw one ulp apart, a centre
// moved by 1e-15 m) must have IoU ~ 1. Before the fix {1.5, 0, 2.5, 4, 2, 1.5, 0.3} against
// yaw 0.3 + 2 pi gave 0.9004, and the second pair below gave 0 (a (-inf, nan) vertex).
TEST(IouTest, NearlyIdenticalBoxesGiveIouNearOne) {
  const Box3D c{1.5, 0.0, 2.5, 4.0, 2.0, 1.5, 0.3};
  Box3D d = c;
  d.yaw = 0.3 + 2.0 * kPi;
  EXPECT_NEAR(Iou3d(c, d), 1.0, 1e-9) << PairToString(c, d);

  BoxSampler sampler(1618);
  DeviationLog log;
  for (int i = 0; i < 300; ++i) {
    const Box3D a = sampler.Next();
    Box3D b = a;
    switch (i % 3) {
      case 0:
        b.yaw = a.yaw + 2.0 * kPi;
        break;
      case 1:
        b.yaw = std::nextafter(a.yaw, 10.0);
        break;
      default:
        b.x = a.x + 1e-15;
        break;
    }
    log.Check(a, b, 1.0, 1e-9);
  }
  EXPECT_EQ(log.failures(), 0) << log.Report();
}

// ---------------------------------------------------------------------------------------------
// Monte-Carlo volume check.

TEST(IouTest, MatchesMonteCarloIntersectionVolume) {
  constexpr int kPairs = 50;
  constexpr int kSamples = 200000;
  BoxSampler sampler(8675309);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> offset(-1.0, 1.0);
  for (int pair = 0; pair < kPairs; ++pair) {
    const Box3D a = sampler.Next();
    // b's centre within ~1 m of a's, so that (nearly) every pair overlaps.
    Box3D b = sampler.Next();
    b.x = a.x + offset(sampler.rng());
    b.y = a.y + offset(sampler.rng());
    b.z = a.z + offset(sampler.rng());

    // Sampling region: the axis-aligned bounding box of both boxes.
    double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
    double z_min = x_min, z_max = -x_min;
    for (const Box3D* box : {&a, static_cast<const Box3D*>(&b)}) {
      for (const Eigen::Vector2d& c : FootprintCcw(*box)) {
        x_min = std::min(x_min, c.x());
        x_max = std::max(x_max, c.x());
        z_min = std::min(z_min, c.y());
        z_max = std::max(z_max, c.y());
      }
    }
    const double y_min = std::min(a.y - a.h, b.y - b.h);
    const double y_max = std::max(a.y, b.y);
    const double region = (x_max - x_min) * (y_max - y_min) * (z_max - z_min);

    int hits = 0;
    for (int s = 0; s < kSamples; ++s) {
      const double px = x_min + (x_max - x_min) * unit(sampler.rng());
      const double py = y_min + (y_max - y_min) * unit(sampler.rng());
      const double pz = z_min + (z_max - z_min) * unit(sampler.rng());
      if (PointInBox(a, px, py, pz) && PointInBox(b, px, py, pz)) ++hits;
    }
    const double p = static_cast<double>(hits) / kSamples;
    const double inter_mc = p * region;
    const double va = a.l * a.w * a.h;
    const double vb = b.l * b.w * b.h;
    const double iou_mc = inter_mc / (va + vb - inter_mc);
    // Standard error of the estimate, propagated through I -> I / (Va + Vb - I), whose derivative
    // is (Va + Vb) / U^2. The tolerance is 5 standard errors plus a small floor.
    const double sigma_inter = region * std::sqrt(p * (1.0 - p) / kSamples);
    const double union_mc = va + vb - inter_mc;
    const double sigma_iou = sigma_inter * (va + vb) / (union_mc * union_mc);
    const double tolerance = std::min(0.02, 5.0 * sigma_iou + 1e-3);
    EXPECT_NEAR(Iou3d(a, b), iou_mc, tolerance)
        << PairToString(a, b) << "\nMonte-Carlo hits " << hits << " of " << kSamples
        << ", sigma_iou " << sigma_iou;
    // The library's intersection volume against the estimate.
    const double inter = FootprintIntersectionArea(a, b) * VerticalOverlap(a, b);
    EXPECT_NEAR(inter, inter_mc, 5.0 * sigma_inter + 1e-3 * region) << PairToString(a, b);
  }
}

// ---------------------------------------------------------------------------------------------
// Degenerate input.

void ExpectFiniteInRange(const Box3D& a, const Box3D& b) {
  const double iou = Iou3d(a, b);
  const double giou = Giou3d(a, b);
  const double bev = IouBev(a, b);
  EXPECT_TRUE(std::isfinite(iou)) << PairToString(a, b);
  EXPECT_TRUE(std::isfinite(giou)) << PairToString(a, b);
  EXPECT_TRUE(std::isfinite(bev)) << PairToString(a, b);
  EXPECT_GE(iou, 0.0) << PairToString(a, b);
  EXPECT_LE(iou, 1.0) << PairToString(a, b);
  EXPECT_GE(giou, -1.0) << PairToString(a, b);
  EXPECT_LE(giou, 1.0) << PairToString(a, b);
  EXPECT_LE(giou, iou) << PairToString(a, b);
  EXPECT_GE(bev, 0.0) << PairToString(a, b);
  EXPECT_LE(bev, 1.0) << PairToString(a, b);
}

TEST(IouTest, DegenerateInputNeverGivesNan) {
  const Box3D zero{};
  const Box3D point{1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.4};
  const Box3D flat_l{0.0, 0.0, 0.0, 0.0, 2.0, 1.5, 0.0};
  const Box3D flat_w{0.0, 0.0, 0.0, 4.0, 0.0, 1.5, 0.7};
  const Box3D flat_h{0.0, 0.0, 0.0, 4.0, 2.0, 0.0, 0.0};
  const Box3D normal{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.2};
  const Box3D far{1e6, 1e6, -1e6, 4.0, 2.0, 1.5, 0.3};
  const Box3D far_shifted{1e6 + 0.5, 1e6 - 0.2, -1e6 + 0.1, 4.1, 1.9, 1.4, 0.35};
  const Box3D far_zero{1e6, 1e6, -1e6, 0.0, 0.0, 0.0, 0.0};
  const Box3D huge{1e6, 0.0, 1e6, 1e6, 1e6, 1e6, 1.0};
  const std::vector<Box3D> boxes = {zero,   point, flat_l,      flat_w,   flat_h,
                                    normal, far,   far_shifted, far_zero, huge};
  for (const Box3D& a : boxes) {
    for (const Box3D& b : boxes) ExpectFiniteInRange(a, b);
  }
  // Degenerate identical boxes are not "identical" in the IoU sense (their volume is zero).
  EXPECT_EQ(Iou3d(zero, zero), 0.0);
  EXPECT_EQ(Iou3d(flat_h, flat_h), 0.0);
  // Far from the origin a near-identical pair still has a high IoU.
  EXPECT_GT(Iou3d(far, far_shifted), 0.5) << PairToString(far, far_shifted);
  EXPECT_EQ(Iou3d(far, far), 1.0);
}

TEST(IouTest, RandomDegenerateInputNeverGivesNan) {
  BoxSampler sampler(2718);
  std::uniform_int_distribution<int> field(0, 5);
  for (int i = 0; i < 2000; ++i) {
    Box3D a = sampler.Next();
    Box3D b = sampler.Next();
    // Zero one or two sizes, sometimes make the pair share centres or corners.
    double* sizes_a[] = {&a.l, &a.w, &a.h};
    double* sizes_b[] = {&b.l, &b.w, &b.h};
    const int fa = field(sampler.rng());
    const int fb = field(sampler.rng());
    if (fa < 3) *sizes_a[fa] = 0.0;
    if (fb < 3) *sizes_b[fb] = 0.0;
    if (i % 3 == 0) {
      b.x = a.x;
      b.z = a.z;
      b.yaw = a.yaw;
    }
    if (i % 5 == 0) {  // far from the origin
      a.x += 1e6;
      b.x += 1e6;
      a.z -= 1e6;
      b.z -= 1e6;
    }
    ExpectFiniteInRange(a, b);
  }
}

// ---------------------------------------------------------------------------------------------
// Box3D::Make.

TEST(Box3DTest, MakeAcceptsValidValues) {
  const Result<Box3D> r = Box3D::Make(-1.0, 2.0, -3.0, 4.0, 1.5, 1.6, -2.0);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(*r, (Box3D{-1.0, 2.0, -3.0, 4.0, 1.5, 1.6, -2.0}));
}

TEST(Box3DTest, MakeRejectsNonFiniteFieldsAndNamesThem) {
  const char* names[] = {"x", "y", "z", "l", "w", "h", "yaw"};
  const double bad_values[] = {std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity()};
  for (int field = 0; field < 7; ++field) {
    for (double bad : bad_values) {
      double v[7] = {1.0, 2.0, 3.0, 4.0, 1.5, 1.6, 0.2};
      v[field] = bad;
      const Result<Box3D> r = Box3D::Make(v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
      ASSERT_FALSE(r.ok()) << "field " << names[field] << " = " << bad;
      EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
      const std::string quoted = std::string("'") + names[field] + "'";
      EXPECT_NE(r.status().message().find(quoted), std::string::npos)
          << "message '" << r.status().message() << "' should name " << quoted;
    }
  }
}

TEST(Box3DTest, MakeRejectsNonPositiveSizesAndNamesThem) {
  const char* names[] = {"l", "w", "h"};
  const double bad_values[] = {0.0, -0.0, -1.0, -1e-300};
  for (int field = 0; field < 3; ++field) {
    for (double bad : bad_values) {
      double v[3] = {4.0, 1.5, 1.6};
      v[field] = bad;
      const Result<Box3D> r = Box3D::Make(1.0, 2.0, 3.0, v[0], v[1], v[2], 0.0);
      ASSERT_FALSE(r.ok()) << "field " << names[field] << " = " << bad;
      EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
      const std::string quoted = std::string("'") + names[field] + "'";
      EXPECT_NE(r.status().message().find(quoted), std::string::npos)
          << "message '" << r.status().message() << "' should name " << quoted;
    }
  }
  // Tiny positive sizes are valid.
  EXPECT_TRUE(Box3D::Make(0.0, 0.0, 0.0, 1e-300, 1e-300, 1e-300, 0.0).ok());
}

// Issue 29: finite but huge boxes (l = 1e6, sizes of 1e300) made the tracker write NaN and
// negative sizes; Make refuses values beyond the bounds of box.h, naming the field and bound.
TEST(Box3DTest, MakeRejectsValuesBeyondTheBoundsAndNamesThem) {
  const char* names[] = {"x", "y", "z", "l", "w", "h", "yaw"};
  const double bounds[] = {kMaxBoxCoordinate, kMaxBoxCoordinate, kMaxBoxCoordinate, kMaxBoxSize,
                           kMaxBoxSize,       kMaxBoxSize,       kMaxBoxYaw};
  for (int field = 0; field < 7; ++field) {
    double v[7] = {1.0, 2.0, 3.0, 4.0, 1.5, 1.6, 0.2};
    v[field] = bounds[field];
    EXPECT_TRUE(Box3D::Make(v[0], v[1], v[2], v[3], v[4], v[5], v[6]).ok()) << names[field];
    if (field < 3 || field == 6) {
      v[field] = -bounds[field];
      EXPECT_TRUE(Box3D::Make(v[0], v[1], v[2], v[3], v[4], v[5], v[6]).ok()) << names[field];
    }
    for (const double bad : {std::nextafter(bounds[field], 1e308), 1e300}) {
      v[field] = field < 3 || field == 6 ? -bad : bad;
      const Result<Box3D> r = Box3D::Make(v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
      ASSERT_FALSE(r.ok()) << names[field] << " = " << v[field];
      EXPECT_NE(r.status().message().find(std::string("'") + names[field] + "'"), std::string::npos)
          << r.status().message();
      EXPECT_NE(r.status().message().find("beyond the bound"), std::string::npos)
          << r.status().message();
    }
  }
  EXPECT_EQ(Box3D::Make(0, 0, 0, 1e6, 1, 1, 0).status().message(),
            "box field 'l' is 1e+06 m, beyond the bound of 1000 m");
}

TEST(Box3DTest, FootprintCornersFollowDocumentedOrder) {
  // Yaw 0: corners 3, 2, 1, 0 of box.h's diagram, i.e. local (x, z) = (-l/2, +w/2),
  // (-l/2, -w/2), (+l/2, -w/2), (+l/2, +w/2), offset by the centre.
  const Box3D b{10.0, 0.0, 20.0, 4.0, 2.0, 1.5, 0.0};
  const auto c = FootprintCcw(b);
  EXPECT_EQ(c[0], Eigen::Vector2d(8.0, 21.0));
  EXPECT_EQ(c[1], Eigen::Vector2d(8.0, 19.0));
  EXPECT_EQ(c[2], Eigen::Vector2d(12.0, 19.0));
  EXPECT_EQ(c[3], Eigen::Vector2d(12.0, 21.0));
  std::vector<Eigen::Vector2d> polygon(c.begin(), c.end());
  EXPECT_DOUBLE_EQ(PolygonArea(polygon), 8.0);
  EXPECT_DOUBLE_EQ(FootprintArea(b), 8.0);
  EXPECT_DOUBLE_EQ(Volume(b), 12.0);
}

// ---------------------------------------------------------------------------------------------
// WrapAngleAb3dmot.

TEST(WrapAngleAb3dmotTest, MapsIntoHalfOpenRange) {
  std::mt19937 rng(123);
  std::uniform_real_distribution<double> angle_dist(-3.0 * kPi, 3.0 * kPi);
  for (int i = 0; i < 10000; ++i) {
    const double angle = angle_dist(rng);
    const double wrapped = WrapAngleAb3dmot(angle);
    EXPECT_GE(wrapped, -kPi) << "angle = " << angle;
    EXPECT_LT(wrapped, kPi) << "angle = " << angle;
    // Same direction.
    EXPECT_NEAR(std::cos(wrapped), std::cos(angle), 1e-12) << "angle = " << angle;
    EXPECT_NEAR(std::sin(wrapped), std::sin(angle), 1e-12) << "angle = " << angle;
  }
  EXPECT_EQ(WrapAngleAb3dmot(0.0), 0.0);
  EXPECT_EQ(WrapAngleAb3dmot(1.0), 1.0);
  EXPECT_EQ(WrapAngleAb3dmot(-kPi), -kPi);
  EXPECT_EQ(WrapAngleAb3dmot(kPi), -kPi);
  EXPECT_DOUBLE_EQ(WrapAngleAb3dmot(1.5 * kPi), -0.5 * kPi);
  EXPECT_DOUBLE_EQ(WrapAngleAb3dmot(-1.5 * kPi), 0.5 * kPi);
  EXPECT_DOUBLE_EQ(WrapAngleAb3dmot(2.5 * kPi), 0.5 * kPi);
  EXPECT_DOUBLE_EQ(WrapAngleAb3dmot(-2.5 * kPi), -0.5 * kPi);
  EXPECT_GE(WrapAngleAb3dmot(-3.0 * kPi), -kPi);
  EXPECT_LT(WrapAngleAb3dmot(-3.0 * kPi), kPi);
  const double just_below = std::nextafter(kPi, 0.0);
  EXPECT_EQ(WrapAngleAb3dmot(just_below), just_below);
}

// ---------------------------------------------------------------------------------------------
// Polygon helpers.

TEST(PolygonHelpersTest, PolygonAreaOfUnitSquare) {
  std::vector<Eigen::Vector2d> square = Square(0.0, 0.0, 1.0);
  EXPECT_DOUBLE_EQ(PolygonArea(square), 1.0);
  std::reverse(square.begin(), square.end());  // clockwise: the area is absolute
  EXPECT_DOUBLE_EQ(PolygonArea(square), 1.0);
  EXPECT_DOUBLE_EQ(PolygonArea(Square(-7.0, 3.0, 2.5)), 6.25);
  // Fewer than three vertices have no area.
  EXPECT_EQ(PolygonArea({}), 0.0);
  EXPECT_EQ(PolygonArea({{0.0, 0.0}, {1.0, 1.0}}), 0.0);
  // A triangle.
  EXPECT_DOUBLE_EQ(PolygonArea({{0.0, 0.0}, {4.0, 0.0}, {0.0, 3.0}}), 6.0);
}

TEST(PolygonHelpersTest, ConvexHullAreaIgnoresInteriorPoints) {
  std::vector<Eigen::Vector2d> points = Square(1.0, 2.0, 3.0);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> inside(0.0, 3.0);
  for (int i = 0; i < 50; ++i) points.emplace_back(1.0 + inside(rng), 2.0 + inside(rng));
  // Points on the edges and a repeated corner.
  points.emplace_back(2.5, 2.0);
  points.emplace_back(4.0, 3.0);
  points.emplace_back(1.0, 2.0);
  std::shuffle(points.begin(), points.end(), rng);
  EXPECT_NEAR(ConvexHullArea(points), 9.0, 1e-12);
  // Degenerate sets.
  EXPECT_EQ(ConvexHullArea({}), 0.0);
  EXPECT_EQ(ConvexHullArea({{0.0, 0.0}, {1.0, 0.0}}), 0.0);
  EXPECT_EQ(ConvexHullArea({{0.0, 0.0}, {1.0, 1.0}, {2.0, 2.0}}), 0.0);
}

TEST(PolygonHelpersTest, ClipIdenticalSquaresKeepsTheSquare) {
  const std::vector<Eigen::Vector2d> square = Square(0.0, 0.0, 2.0);
  const std::vector<Eigen::Vector2d> clipped = ClipConvexPolygon(square, square);
  EXPECT_DOUBLE_EQ(PolygonArea(clipped), 4.0);
  // Overlapping squares: [0, 2]^2 and [1, 3]^2 share a unit square.
  EXPECT_NEAR(PolygonArea(ClipConvexPolygon(square, Square(1.0, 1.0, 2.0))), 1.0, 1e-12);
  // A square inside the clip region is returned unchanged.
  EXPECT_NEAR(PolygonArea(ClipConvexPolygon(Square(0.5, 0.5, 1.0), square)), 1.0, 1e-12);
  // Disjoint squares clip to nothing.
  EXPECT_EQ(PolygonArea(ClipConvexPolygon(square, Square(5.0, 5.0, 1.0))), 0.0);
  // An empty clip polygon leaves the subject as it is.
  EXPECT_EQ(ClipConvexPolygon(square, {}), square);
}

TEST(ImageBoxOverlapTest, ClosedForms) {
  // [0, 2]^2 and [1, 3]^2: intersection 1, union 7, first box's area 4.
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(0, 0, 2, 2, 1, 1, 3, 3, false), 1.0 / 7.0);
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(0, 0, 2, 2, 1, 1, 3, 3, true), 1.0 / 4.0);
  // Contained: [1, 2]^2 inside [0, 4]^2.
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(0, 0, 4, 4, 1, 1, 2, 2, false), 1.0 / 16.0);
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(0, 0, 4, 4, 1, 1, 2, 2, true), 1.0 / 16.0);
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(1, 1, 2, 2, 0, 0, 4, 4, true), 1.0);
  // Identical.
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(10, 20, 50, 80, 10, 20, 50, 80, false), 1.0);
  // Rectangles: [0, 10] x [0, 4] and [5, 15] x [2, 6]: intersection 5 * 2 = 10, union 70.
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(0, 0, 10, 4, 5, 2, 15, 6, false), 10.0 / 70.0);
  EXPECT_DOUBLE_EQ(ImageBoxOverlap(0, 0, 10, 4, 5, 2, 15, 6, true), 10.0 / 40.0);
  // Non-overlapping and touching give 0, in both variants.
  for (bool over_first : {false, true}) {
    EXPECT_EQ(ImageBoxOverlap(0, 0, 1, 1, 2, 2, 3, 3, over_first), 0.0);
    EXPECT_EQ(ImageBoxOverlap(0, 0, 1, 1, 1, 0, 2, 1, over_first), 0.0);  // shared edge
    EXPECT_EQ(ImageBoxOverlap(0, 0, 1, 1, 0, 5, 1, 6, over_first), 0.0);  // overlap in x only
  }
}

}  // namespace
}  // namespace cdkf
