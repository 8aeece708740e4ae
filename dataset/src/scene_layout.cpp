// The scene generator's road layouts (scene_sim_internal.h).
#include <algorithm>

#include "scene_sim_internal.h"

namespace cdkf::dataset::internal {
namespace {

// The walls of a block [x0, x1] x [y0, y1] as `tile`-sized pieces along its perimeter (pieces
// are small so that ordering occluders by centre range stays right).
void AddBlock(double x0, double y0, double x1, double y1, double tile, Layout* layout) {
  for (double x = x0; x < x1 - 1e-9; x += tile) {
    const double l = std::min(tile, x1 - x);
    layout->occluders.push_back({x + l / 2, y0 + 0.5, l, 1.0});
    layout->occluders.push_back({x + l / 2, y1 - 0.5, l, 1.0});
  }
  for (double y = y0 + 1; y < y1 - 1 - 1e-9; y += tile) {
    const double w = std::min(tile, y1 - 1 - y);
    layout->occluders.push_back({x0 + 0.5, y + w / 2, 1.0, w});
    layout->occluders.push_back({x1 - 0.5, y + w / 2, 1.0, w});
  }
}

}  // namespace

Layout MakeLayout(int index) {
  Layout layout;
  const double right_lanes[] = {-kLaneWidth / 2, -kLaneWidth * 1.5};
  switch (index % 3) {
    case 0: {  // a straight two-way road, two lanes each way
      layout.name = "straight";
      Path p(-600, 0, 0);
      p.Add(1200, 0);
      for (const Path& q : {p, p.Reversed()}) {
        layout.routes.push_back(
            {q, {right_lanes[0], right_lanes[1]}, -kLaneWidth * 2 - 1.2, true, true, -1, -1, -1});
      }
      break;
    }
    case 1: {  // a road with a 90 degree curve of radius 100 m
      layout.name = "curve";
      Path p(-450, 0, 0);
      p.Add(450, 0);
      p.Add(100 * kDetPi / 2, 1.0 / 100);
      p.Add(450, 0);
      for (const Path& q : {p, p.Reversed()}) {
        layout.routes.push_back(
            {q, {right_lanes[0], right_lanes[1]}, -kLaneWidth * 2 - 1.2, true, true, -1, -1, -1});
      }
      break;
    }
    default: {  // a four-way intersection of two single-lane two-way roads
      layout.name = "intersection";
      constexpr double kArm = 600, kBox = 7.0, kLane = kLaneWidth / 2;
      for (int approach = 0; approach < 4; ++approach) {
        // Built for the eastbound approach (y = -kLane), then rotated.
        Path straight(-kArm, -kLane, 0);
        straight.Add(2 * kArm, 0);
        Path right(-kArm, -kLane, 0);
        right.Add(kArm - kBox, 0);
        right.Add(5.25 * kDetPi / 2, -1.0 / 5.25);
        right.Add(kArm - kBox, 0);
        Path left(-kArm, -kLane, 0);
        left.Add(kArm - kBox, 0);
        left.Add(8.75 * kDetPi / 2, 1.0 / 8.75);
        left.Add(kArm - kBox, 0);
        const double angle = approach * kDetPi / 2;
        layout.routes.push_back({straight.Rotated(angle),
                                 {0.0},
                                 -kLaneWidth - 0.4,
                                 true,
                                 false,
                                 approach,
                                 kArm - kBox,
                                 kArm + kBox});
        layout.routes.push_back({right.Rotated(angle),
                                 {0.0},
                                 0,
                                 false,
                                 false,
                                 approach,
                                 kArm - kBox,
                                 kArm - kBox + 5.25 * kDetPi / 2});
        layout.routes.push_back({left.Rotated(angle),
                                 {0.0},
                                 0,
                                 false,
                                 false,
                                 approach,
                                 kArm - kBox,
                                 kArm - kBox + 8.75 * kDetPi / 2});
      }
      // Buildings on the four corners: the cross road is hidden until one is near the crossing.
      for (double sx : {-1.0, 1.0})
        for (double sy : {-1.0, 1.0}) {
          const double a0 = 12, a1 = 92;
          AddBlock(sx > 0 ? a0 : -a1, sy > 0 ? a0 : -a1, sx > 0 ? a1 : -a0, sy > 0 ? a1 : -a0, 6.0,
                   &layout);
        }
      break;
    }
  }
  return layout;
}

}  // namespace cdkf::dataset::internal
