#include "cdkf/geometry/ciou.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "cdkf/geometry/iou.h"

namespace cdkf {

namespace {

// rho^2 / c^2 of ciou.h, in [0, 1]. The ratio is scale invariant, so both boxes are first divided
// by the largest magnitude among their fields: then no corner, difference or square can overflow
// (coordinates near DBL_MAX) or underflow to 0 / 0 (boxes of 1e-300 m), and every finite input
// gives a finite ratio. Identical boxes are scaled identically, so their rho stays exactly 0.
double CentreDistanceRatio(const PreparedBox& pa, const PreparedBox& pb) {
  const Box3D& a = pa.box;
  const Box3D& b = pb.box;
  // The largest |field| of both boxes (max skips NaN fields, as a running std::max does).
  const double scale = std::max(pa.max_abs, pb.max_abs);
  // All fields zero: both boxes are one point, rho = c = 0. (A non-finite field also lands here.)
  if (!(scale > 0.0) || !std::isfinite(scale)) return 0.0;

  const auto scaled = [scale](const Box3D& box) {
    return Box3D{box.x / scale, box.y / scale, box.z / scale, box.l / scale,
                 box.w / scale, box.h / scale, box.yaw};
  };
  const Box3D sa = scaled(a);
  const Box3D sb = scaled(b);

  // rho: centre to centre; the vertical centre of a box is y - h / 2.
  const double dx = sa.x - sb.x;
  const double dy = (sa.y - sa.h / 2.0) - (sb.y - sb.h / 2.0);
  const double dz = sa.z - sb.z;
  const double rho2 = dx * dx + dy * dy + dz * dz;

  // c: the axis-aligned box enclosing the 16 corners. The footprint corners give the x and z
  // ranges (they are the same at both heights), the heights y and y - h the y range.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double x_min = kInf, x_max = -kInf, z_min = kInf, z_max = -kInf;
  for (const auto& corners :
       {FootprintCcw(sa, pa.cos_yaw, pa.sin_yaw), FootprintCcw(sb, pb.cos_yaw, pb.sin_yaw)}) {
    for (const Eigen::Vector2d& corner : corners) {
      x_min = std::min(x_min, corner.x());
      x_max = std::max(x_max, corner.x());
      z_min = std::min(z_min, corner.y());
      z_max = std::max(z_max, corner.y());
    }
  }
  const double y_max = std::max({sa.y, sa.y - sa.h, sb.y, sb.y - sb.h});
  const double y_min = std::min({sa.y, sa.y - sa.h, sb.y, sb.y - sb.h});
  const double cx = x_max - x_min;
  const double cy = y_max - y_min;
  const double cz = z_max - z_min;
  const double c2 = cx * cx + cy * cy + cz * cz;

  if (!(c2 > 0.0)) return 0.0;  // both boxes are the same point
  const double ratio = rho2 / c2;
  // The centres lie in the enclosing box, so rho <= c; the clamp only absorbs rounding.
  return std::isfinite(ratio) ? std::clamp(ratio, 0.0, 1.0) : 0.0;
}

}  // namespace

double Ciou3d(const Box3D& a, const Box3D& b) { return Ciou3d(PreparedBox(a), PreparedBox(b)); }

double Ciou3d(const PreparedBox& a, const PreparedBox& b) {
  constexpr double kPi = std::numbers::pi;
  const double iou = Iou3d(a, b);
  const double distance_term = CentreDistanceRatio(a, b);
  // aspect = atan(l / w), written as atan2 so that w == 0 gives the limit pi / 2 and l == w == 0
  // gives 0 instead of NaN.
  const double angle_gap = a.aspect - b.aspect;
  const double v = std::isfinite(angle_gap) ? 4.0 / (kPi * kPi) * angle_gap * angle_gap : 0.0;
  // alpha = v / ((1 - IoU) + v); with v > 0 the denominator is positive since IoU <= 1.
  const double alpha = v > 0.0 ? v / ((1.0 - iou) + v) : 0.0;
  return iou - distance_term - alpha * v;
}

}  // namespace cdkf
