// Test messages for boxes: every field with full precision, so that a failing input can be
// pasted back into a test.
#pragma once

#include <cstdio>
#include <string>

#include "cdkf/geometry/box.h"

namespace cdkf::testing {

inline std::string BoxToString(const Box3D& b) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "Box3D{x=%.17g, y=%.17g, z=%.17g, l=%.17g, w=%.17g, h=%.17g, yaw=%.17g}", b.x, b.y,
                b.z, b.l, b.w, b.h, b.yaw);
  return buf;
}

inline std::string PairToString(const Box3D& a, const Box3D& b) {
  return "box a = " + BoxToString(a) + "\nbox b = " + BoxToString(b);
}

}  // namespace cdkf::testing
