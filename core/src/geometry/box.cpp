#include "cdkf/geometry/box.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace cdkf {

Result<Box3D> Box3D::Make(double x, double y, double z, double l, double w, double h, double yaw) {
  const struct {
    const char* name;
    double value;
    bool positive;
    double bound;  // |value| <= bound
    const char* unit;
  } fields[] = {{"x", x, false, kMaxBoxCoordinate, "m"}, {"y", y, false, kMaxBoxCoordinate, "m"},
                {"z", z, false, kMaxBoxCoordinate, "m"}, {"l", l, true, kMaxBoxSize, "m"},
                {"w", w, true, kMaxBoxSize, "m"},        {"h", h, true, kMaxBoxSize, "m"},
                {"yaw", yaw, false, kMaxBoxYaw, "rad"}};
  for (const auto& f : fields) {
    if (!std::isfinite(f.value)) {
      return Status::InvalidArgument(std::string("box field '") + f.name + "' is not finite");
    }
    if (f.positive && !(f.value > 0.0)) {
      return Status::InvalidArgument(std::string("box field '") + f.name +
                                     "' must be positive, got " + std::to_string(f.value));
    }
    if (std::abs(f.value) > f.bound) {
      char text[96];
      std::snprintf(text, sizeof text, "' is %g %s, beyond the bound of %g %s", f.value, f.unit,
                    f.bound, f.unit);
      return Status::InvalidArgument(std::string("box field '") + f.name + text);
    }
  }
  return Box3D{x, y, z, l, w, h, yaw};
}

std::array<Eigen::Vector2d, 4> FootprintCcw(const Box3D& box) {
  return FootprintCcw(box, std::cos(box.yaw), std::sin(box.yaw));
}

std::array<Eigen::Vector2d, 4> FootprintCcw(const Box3D& box, double c, double s) {
  const double hl = box.l / 2.0;
  const double hw = box.w / 2.0;
  // Local (x, z) of corners 3, 2, 1, 0; rotated by roty(yaw): x' = c x + s z, z' = -s x + c z.
  const double local[4][2] = {{-hl, hw}, {-hl, -hw}, {hl, -hw}, {hl, hw}};
  std::array<Eigen::Vector2d, 4> out;
  for (int i = 0; i < 4; ++i) {
    const double lx = local[i][0];
    const double lz = local[i][1];
    out[i] = Eigen::Vector2d(c * lx + s * lz + box.x, -s * lx + c * lz + box.z);
  }
  return out;
}

double FootprintArea(const Box3D& box) { return box.w * box.l; }

double Volume(const Box3D& box) { return box.w * box.l * box.h; }

double WrapAngleAb3dmot(double angle) {
  constexpr double kPi = std::numbers::pi;
  if (angle >= kPi) angle -= kPi * 2;
  if (angle < -kPi) angle += kPi * 2;
  return angle;
}

}  // namespace cdkf
