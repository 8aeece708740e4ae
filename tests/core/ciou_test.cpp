// Tests of the 3D Complete IoU (ciou.h): exact value on identical boxes, symmetry, bounds and the
// order against IoU3D, the closed form of two shifted axis-aligned boxes, the aspect-ratio term
// of concentric boxes, a reference evaluation of the formula on random pairs, monotone decrease
// as a box slides away (also after the overlap ends), invariance under the rigid motions that
// keep the axis-aligned enclosing box, and finite values on degenerate input.
#include "cdkf/geometry/ciou.h"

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

namespace cdkf {
namespace {

using testing::BoxToString;
using testing::PairToString;

constexpr double kPi = std::numbers::pi;

// Random boxes with centres within a few metres of the origin (`spread` scales the centres), so
// that with the default spread many pairs overlap.
class BoxSampler {
 public:
  explicit BoxSampler(uint32_t seed, double spread = 1.0) : rng_(seed), spread_(spread) {}

  Box3D Next() {
    std::uniform_real_distribution<double> xz(-3.0 * spread_, 3.0 * spread_);
    std::uniform_real_distribution<double> y(-1.5 * spread_, 1.5 * spread_);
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
  double spread_;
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

// Moves box b so that its 3D centre (vertical centre y - h / 2) is the one of box a.
Box3D Recentre(const Box3D& b, const Box3D& a) {
  Box3D m = b;
  m.x = a.x;
  m.z = a.z;
  m.y = (a.y - a.h / 2.0) + b.h / 2.0;
  return m;
}

// CIoU evaluated from ciou.h's formula, independently of the library except for Iou3d: the eight
// corners come from box.h's definition, world = roty(yaw) * local + centre.
double ReferenceCiou(const Box3D& a, const Box3D& b) {
  double lo[3] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                  std::numeric_limits<double>::infinity()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (const Box3D* box : {&a, &b}) {
    const double c = std::cos(box->yaw);
    const double s = std::sin(box->yaw);
    for (double sx : {-0.5, 0.5}) {
      for (double sz : {-0.5, 0.5}) {
        for (double up : {0.0, 1.0}) {
          const double lx = sx * box->l;
          const double lz = sz * box->w;
          const double p[3] = {c * lx + s * lz + box->x, box->y - up * box->h,
                               -s * lx + c * lz + box->z};
          for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], p[k]);
            hi[k] = std::max(hi[k], p[k]);
          }
        }
      }
    }
  }
  double c2 = 0.0;
  for (int k = 0; k < 3; ++k) c2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
  const double dx = a.x - b.x;
  const double dy = (a.y - a.h / 2.0) - (b.y - b.h / 2.0);
  const double dz = a.z - b.z;
  const double rho2 = dx * dx + dy * dy + dz * dz;
  const double gap = std::atan(a.l / a.w) - std::atan(b.l / b.w);
  const double v = 4.0 / (kPi * kPi) * gap * gap;
  const double iou = Iou3d(a, b);
  const double alpha = v == 0.0 ? 0.0 : v / ((1.0 - iou) + v);
  return iou - rho2 / c2 - alpha * v;
}

// ---------------------------------------------------------------------------------------------
// Identical boxes.

TEST(CiouTest, IdenticalBoxesGiveExactlyOne) {
  const double yaws[] = {0.0, kPi / 2.0, 0.3, -2.9, kPi, -kPi, 1e-12};
  for (double yaw : yaws) {
    const Box3D b{1.5, -0.7, 12.25, 4.2, 1.8, 1.6, yaw};
    EXPECT_EQ(Ciou3d(b, b), 1.0) << BoxToString(b);
  }
  BoxSampler sampler(11);
  for (int i = 0; i < 500; ++i) {
    const Box3D b = sampler.Next();
    const Box3D copy = b;
    EXPECT_EQ(Ciou3d(b, copy), 1.0) << BoxToString(b);
  }
  // Far from the origin and at extreme scales, still exactly 1.
  const Box3D far{1e6, -1e6, 1e6, 4.0, 2.0, 1.5, 0.3};
  EXPECT_EQ(Ciou3d(far, far), 1.0);
  const Box3D tiny{1e-3, 0.0, 0.0, 1e-100, 2e-100, 3e-100, 0.3};
  EXPECT_EQ(Ciou3d(tiny, tiny), 1.0);
}

// A box of zero volume has IoU 0 with itself (iou.h), and CIoU follows: centre and aspect terms
// are 0, so the value is 0 rather than 1.
TEST(CiouTest, IdenticalDegenerateBoxesFollowIou) {
  const Box3D zero{};
  const Box3D flat{1.0, 2.0, 3.0, 4.0, 2.0, 0.0, 0.4};
  EXPECT_EQ(Ciou3d(zero, zero), 0.0);
  EXPECT_EQ(Ciou3d(flat, flat), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Symmetry, bounds, order against IoU3D, and the reference formula on random pairs.

TEST(CiouTest, SymmetricOnRandomPairs) {
  for (double spread : {1.0, 5.0}) {
    BoxSampler sampler(20240611, spread);
    for (int i = 0; i < 2000; ++i) {
      const Box3D a = sampler.Next();
      const Box3D b = sampler.Next();
      EXPECT_NEAR(Ciou3d(a, b), Ciou3d(b, a), 1e-12) << PairToString(a, b);
    }
  }
}

TEST(CiouTest, WithinBoundsAndNeverAboveIouOnRandomPairs) {
  int overlapping = 0;
  int disjoint = 0;
  for (double spread : {0.3, 1.0, 5.0, 100.0}) {
    BoxSampler sampler(7, spread);
    for (int i = 0; i < 2000; ++i) {
      const Box3D a = sampler.Next();
      const Box3D b = sampler.Next();
      const double iou = Iou3d(a, b);
      const double ciou = Ciou3d(a, b);
      (iou > 0.0 ? overlapping : disjoint)++;
      EXPECT_LE(ciou, iou) << PairToString(a, b);
      EXPECT_GT(ciou, -2.0) << PairToString(a, b);
      EXPECT_LE(ciou, 1.0) << PairToString(a, b);
      // A distinct pair is below 1: its centres or its aspect ratios differ.
      EXPECT_LT(ciou, 1.0) << PairToString(a, b);
    }
  }
  // The samplers are meant to produce both kinds of pairs; otherwise the test says little.
  EXPECT_GT(overlapping, 1000);
  EXPECT_GT(disjoint, 1000);
}

TEST(CiouTest, MatchesReferenceFormulaOnRandomPairs) {
  for (double spread : {0.3, 1.0, 5.0}) {
    BoxSampler sampler(31415, spread);
    for (int i = 0; i < 2000; ++i) {
      const Box3D a = sampler.Next();
      const Box3D b = sampler.Next();
      EXPECT_NEAR(Ciou3d(a, b), ReferenceCiou(a, b), 1e-12) << PairToString(a, b);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Closed forms.

// Two equal axis-aligned l x w x h boxes shifted by d along x: IoU = max(0, l - d) / (l + d) for
// d < l (intersection (l - d) w h, union (l + d) w h), rho = d, the enclosing box is
// (l + d) x h x w, and v = 0.
double ShiftedEqualBoxesCiou(double l, double w, double h, double d) {
  const double iou = d < l ? (l - d) / (l + d) : 0.0;
  return iou - d * d / ((l + d) * (l + d) + w * w + h * h);
}

TEST(CiouTest, ClosedFormForEqualAxisAlignedBoxesShiftedAlongX) {
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  for (double d : {0.0, 0.25, 1.0, 2.0, 3.5, 4.0, 5.0, 10.0, 100.0, 1e4}) {
    Box3D b = a;
    b.x = a.x + d;
    EXPECT_NEAR(Ciou3d(a, b), ShiftedEqualBoxesCiou(a.l, a.w, a.h, d), 1e-12) << PairToString(a, b);
  }
  // Hand-checked value: d = 2 gives IoU 2 / 6 and rho^2 / c^2 = 4 / (36 + 4 + 2.25).
  Box3D b = a;
  b.x = 2.0;
  EXPECT_NEAR(Ciou3d(a, b), 1.0 / 3.0 - 4.0 / 42.25, 1e-12);

  // Random sizes, positions and shifts. A yaw of pi swaps the corners but not the footprint.
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> size(0.2, 8.0);
  std::uniform_real_distribution<double> pos(-20.0, 20.0);
  std::uniform_real_distribution<double> shift(0.0, 3.0);
  for (int i = 0; i < 1000; ++i) {
    const Box3D p{
        pos(rng), pos(rng), pos(rng), size(rng), size(rng), size(rng), i % 2 == 0 ? 0.0 : kPi};
    const double d = shift(rng) * p.l;
    Box3D q = p;
    q.x = p.x + d;
    EXPECT_NEAR(Ciou3d(p, q), ShiftedEqualBoxesCiou(p.l, p.w, p.h, d), 1e-9)
        << PairToString(p, q) << "\nd = " << d;
  }
}

// Concentric boxes: rho = 0, so CIoU = IoU - alpha v with alpha = v / ((1 - IoU) + v).
double AspectPenalty(double iou, double l_a, double w_a, double l_b, double w_b) {
  const double gap = std::atan(l_a / w_a) - std::atan(l_b / w_b);
  const double v = 4.0 / (kPi * kPi) * gap * gap;
  return v * v / ((1.0 - iou) + v);
}

TEST(CiouTest, AspectTermForConcentricBoxes) {
  // A 4 x 2 footprint and a 2 x 4 one, both 1.5 high: intersection 2 x 2, union 12, IoU 1/3.
  const Box3D a{1.0, 0.5, -2.0, 4.0, 2.0, 1.5, 0.0};
  Box3D b = a;
  b.l = 2.0;
  b.w = 4.0;
  EXPECT_NEAR(Iou3d(a, b), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(Ciou3d(a, b), 1.0 / 3.0 - AspectPenalty(1.0 / 3.0, 4.0, 2.0, 2.0, 4.0), 1e-12)
      << PairToString(a, b);
  // A 4 x 2 footprint inside a 6 x 2 one: intersection 8, union 12, IoU 2/3.
  Box3D c = a;
  c.l = 6.0;
  EXPECT_NEAR(Ciou3d(a, c), 2.0 / 3.0 - AspectPenalty(2.0 / 3.0, 4.0, 2.0, 6.0, 2.0), 1e-12)
      << PairToString(a, c);
  // Same aspect ratio, different size: v = 0, so CIoU is IoU (8 / 18 of the footprint).
  Box3D d = a;
  d.l = 6.0;
  d.w = 3.0;
  EXPECT_NEAR(Ciou3d(a, d), 8.0 / 18.0, 1e-12) << PairToString(a, d);

  // Random concentric pairs, any yaw and height: IoU3D - CIoU is exactly the aspect penalty.
  BoxSampler sampler(2024);
  for (int i = 0; i < 1000; ++i) {
    const Box3D p = sampler.Next();
    const Box3D q = Recentre(sampler.Next(), p);
    const double iou = Iou3d(p, q);
    EXPECT_NEAR(iou - Ciou3d(p, q), AspectPenalty(iou, p.l, p.w, q.l, q.w), 1e-12)
        << PairToString(p, q);
  }
}

// ---------------------------------------------------------------------------------------------
// Monotone decrease as one box slides away.

// Slides b (which starts concentric with a) along +x through the offsets `ts`, and expects CIoU
// to fall strictly at every step. Returns how many offsets left the boxes disjoint.
int ExpectStrictlyDecreasingAlongX(const Box3D& a, const Box3D& b_start,
                                   const std::vector<double>& ts) {
  int disjoint = 0;
  double previous = std::numeric_limits<double>::infinity();
  double previous_t = 0.0;
  for (double t : ts) {
    Box3D b = b_start;
    b.x = b_start.x + t;
    const double ciou = Ciou3d(a, b);
    if (Iou3d(a, b) == 0.0) ++disjoint;
    EXPECT_LT(ciou, previous) << PairToString(a, b) << "\nat offset " << t << " after "
                              << previous_t;
    if (!(ciou < previous)) break;  // one report per pair
    previous = ciou;
    previous_t = t;
  }
  return disjoint;
}

std::vector<double> SlideOffsets() {
  std::vector<double> ts;
  for (int k = 0; k <= 400; ++k) ts.push_back(0.05 * k);      // through the overlap, 0 to 20 m
  for (double t = 25.0; t < 2e4; t *= 1.25) ts.push_back(t);  // far apart
  return ts;
}

TEST(CiouTest, StrictlyDecreasingAsBoxSlidesAwayAlongX) {
  const std::vector<double> ts = SlideOffsets();
  // Hand-picked pairs: equal boxes, a smaller box inside a larger one (IoU is flat until the
  // small box reaches the edge), and a turned box of another aspect ratio.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  const Box3D inside{0.0, 0.0, 0.0, 1.0, 0.5, 0.5, 0.0};
  const Box3D turned{0.0, 0.0, 0.0, 3.0, 1.0, 2.5, 0.7};
  for (const Box3D& b : {a, inside, turned}) {
    const Box3D start = Recentre(b, a);
    EXPECT_GT(ExpectStrictlyDecreasingAlongX(a, start, ts), 100) << PairToString(a, start);
  }
  // Random pairs, starting concentric. Both boxes are centrally symmetric about the common
  // centre, so the overlap only shrinks as b slides; the centre term grows strictly throughout.
  BoxSampler sampler(1234);
  for (int i = 0; i < 200; ++i) {
    const Box3D p = sampler.Next();
    const Box3D q = Recentre(sampler.Next(), p);
    EXPECT_GT(ExpectStrictlyDecreasingAlongX(p, q, ts), 50) << PairToString(p, q);
  }
}

TEST(CiouTest, DisjointBoxesStillRankByDistance) {
  // IoU is 0 for both, but the nearer box has the higher CIoU.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  Box3D near = a;
  near.x = 6.0;
  Box3D far = a;
  far.x = 12.0;
  EXPECT_EQ(Iou3d(a, near), 0.0);
  EXPECT_EQ(Iou3d(a, far), 0.0);
  EXPECT_LT(Ciou3d(a, near), 0.0);
  EXPECT_GT(Ciou3d(a, near), Ciou3d(a, far));
  // Separated vertically only: the same ranking.
  Box3D above = a;
  above.y = 3.0;
  Box3D higher = a;
  higher.y = 8.0;
  EXPECT_EQ(Iou3d(a, above), 0.0);
  EXPECT_GT(Ciou3d(a, above), Ciou3d(a, higher));
}

// ---------------------------------------------------------------------------------------------
// Rigid motion.

// ciou.h defines c with the box enclosing both boxes along the x, y and z axes, so CIoU is
// invariant under translations and under rotations about y that map those axes onto themselves
// (quarter turns). IoU, rho and v are invariant under every rotation about y; c is not.
TEST(CiouTest, InvariantUnderTranslationAndQuarterTurnsAboutVerticalAxis) {
  BoxSampler sampler(555);
  std::uniform_real_distribution<double> shift(-50.0, 50.0);
  std::uniform_int_distribution<int> quarter(0, 3);
  for (double spread : {0.5, 1.0, 4.0}) {
    for (int i = 0; i < 700; ++i) {
      const Box3D a = sampler.Next();
      Box3D b = sampler.Next();
      b.x = a.x + spread * (b.x - a.x);
      b.z = a.z + spread * (b.z - a.z);
      const double angle = quarter(sampler.rng()) * kPi / 2.0;
      const double dx = shift(sampler.rng());
      const double dy = shift(sampler.rng());
      const double dz = shift(sampler.rng());
      const Box3D ma = MoveBox(a, angle, dx, dy, dz);
      const Box3D mb = MoveBox(b, angle, dx, dy, dz);
      EXPECT_NEAR(Ciou3d(a, b), Ciou3d(ma, mb), 1e-9)
          << PairToString(a, b) << "\nmoved by angle " << angle << ", (" << dx << ", " << dy << ", "
          << dz << ")";
    }
  }
}

TEST(CiouTest, GeneralRotationChangesOnlyTheEnclosingBoxTerm) {
  // Equal boxes 6 m apart along x: enclosing box 10 x 1.5 x 2. Turned by 45 degrees about y the
  // axis-aligned enclosing box grows, so the centre term shrinks and CIoU rises.
  const Box3D a{0.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.0};
  Box3D b = a;
  b.x = 6.0;
  const double before = Ciou3d(a, b);
  EXPECT_NEAR(before, -36.0 / (100.0 + 2.25 + 4.0), 1e-12);
  const Box3D ma = MoveBox(a, kPi / 4.0, 0.0, 0.0, 0.0);
  const Box3D mb = MoveBox(b, kPi / 4.0, 0.0, 0.0, 0.0);
  EXPECT_GT(Ciou3d(ma, mb), before + 0.01) << PairToString(ma, mb);
  EXPECT_NEAR(Ciou3d(ma, mb), ReferenceCiou(ma, mb), 1e-12) << PairToString(ma, mb);
  // Any rotation still matches the formula, with the enclosing box of the moved corners.
  BoxSampler sampler(77);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  for (int i = 0; i < 500; ++i) {
    const double t = angle(sampler.rng());
    const Box3D p = MoveBox(sampler.Next(), t, 1.0, 2.0, 3.0);
    const Box3D q = MoveBox(sampler.Next(), t, 1.0, 2.0, 3.0);
    EXPECT_NEAR(Ciou3d(p, q), ReferenceCiou(p, q), 1e-12) << PairToString(p, q);
  }
}

// ---------------------------------------------------------------------------------------------
// Degenerate input.

TEST(CiouTest, DegenerateInputIsFinite) {
  const Box3D zero{};
  const Box3D point{1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.4};
  const Box3D flat_l{0.0, 0.0, 0.0, 0.0, 2.0, 1.5, 0.0};
  const Box3D flat_w{0.0, 0.0, 0.0, 4.0, 0.0, 1.5, 0.7};
  const Box3D flat_h{0.0, 0.0, 0.0, 4.0, 2.0, 0.0, 0.0};
  const Box3D normal{5.0, 0.0, 0.0, 4.0, 2.0, 1.5, 0.2};
  const Box3D far{1e6, 1e6, -1e6, 4.0, 2.0, 1.5, 0.3};
  const Box3D far_zero{1e6, 1e6, -1e6, 0.0, 0.0, 0.0, 0.0};
  const Box3D huge{1e6, 0.0, 1e6, 1e6, 1e6, 1e6, 1.0};
  const double big = std::numeric_limits<double>::max() / 4.0;
  const Box3D extreme{big, -big, big, 1.0, 2.0, 3.0, 0.1};
  const Box3D extreme_far{-big, big, -big, big, big, big, -0.1};
  const Box3D minute{1e-300, 0.0, -1e-300, 1e-300, 3e-300, 2e-300, 0.2};
  const Box3D denormal{0.0, 0.0, 0.0, 4e-320, 0.0, 1e-320, 0.0};
  const std::vector<Box3D> boxes = {zero,     point, flat_l,  flat_w,      flat_h, normal,  far,
                                    far_zero, huge,  extreme, extreme_far, minute, denormal};
  for (const Box3D& a : boxes) {
    for (const Box3D& b : boxes) {
      if (&a == &b) continue;  // identical pairs are covered above (symmetry is trivial there)
      const double ciou = Ciou3d(a, b);
      EXPECT_TRUE(std::isfinite(ciou)) << PairToString(a, b);
      EXPECT_GT(ciou, -2.0) << PairToString(a, b);
      EXPECT_LE(ciou, 1.0) << PairToString(a, b);
      EXPECT_LE(ciou, Iou3d(a, b)) << PairToString(a, b);
    }
  }
  // Two distinct points: rho = c, and nothing else contributes.
  EXPECT_EQ(Ciou3d(zero, point), -1.0);
  // A zero-width box against a zero-length one: v = 1, alpha = 1 / 2.
  const Box3D flat_w_centred{0.0, 0.0, 0.0, 4.0, 0.0, 1.5, 0.0};
  EXPECT_NEAR(Ciou3d(flat_l, flat_w_centred), -0.5, 1e-12);
  for (const Box3D& b : boxes) EXPECT_TRUE(std::isfinite(Ciou3d(b, b))) << BoxToString(b);
}

TEST(CiouTest, RandomDegenerateInputIsFinite) {
  BoxSampler sampler(2718);
  std::uniform_int_distribution<int> field(0, 5);
  for (int i = 0; i < 2000; ++i) {
    Box3D a = sampler.Next();
    Box3D b = sampler.Next();
    // Zero one size of each box (or none), sometimes share centres, sometimes move far out.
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
    if (i % 5 == 0) {
      a.x += 1e6;
      b.x += 1e6;
      a.z -= 1e6;
      b.z -= 1e6;
    }
    const double ciou = Ciou3d(a, b);
    EXPECT_TRUE(std::isfinite(ciou)) << PairToString(a, b);
    EXPECT_GT(ciou, -2.0) << PairToString(a, b);
    EXPECT_LE(ciou, Iou3d(a, b)) << PairToString(a, b);
    // Symmetric up to the asymmetry of Iou3d itself, which far from the origin reaches 1e-6
    // (its clipper works in absolute coordinates); d CIoU / d IoU = 1 + alpha^2 <= 2.
    const double iou_gap = std::abs(Iou3d(a, b) - Iou3d(b, a));
    EXPECT_NEAR(ciou, Ciou3d(b, a), 2.0 * iou_gap + 1e-12) << PairToString(a, b);
  }
}

}  // namespace
}  // namespace cdkf
