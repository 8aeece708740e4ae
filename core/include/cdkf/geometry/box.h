// Box3D: an oriented 3D bounding box in AB3DMOT's box convention.
//
// This is the one box type of CDKF-Track. Its fields are the seven box fields of an AB3DMOT /
// KITTI tracking file, by name. The axis roles are AB3DMOT's (KITTI camera frame):
//
//              y = vertical axis (KITTI: down; V2V4Real files: the LiDAR height)
//              |
//              |        the footprint lies in the (x, z) plane and is rotated about y by yaw;
//              +------ x   the box spans [y - h, y] along y.
//             /
//            z
//
// In the box's own frame, before rotation, the length l runs along x and the width w along z.
// Corner order (AB3DMOT's box2corners3d_camcoord), corners 0..3 at y, corners 4..7 at y - h:
//
//          1 -------- 0
//         /|         /|        0 = (+l/2, +w/2)   1 = (+l/2, -w/2)
//        2 -------- 3 .        2 = (-l/2, -w/2)   3 = (-l/2, +w/2)   (local x, z)
//        | |        | |        4..7 = 0..3 shifted to y - h
//        . 5 -------- 4
//        |/         |/
//        6 -------- 7
//
// World coordinates of a corner: [x_c; y_c; z_c] = roty(yaw) * local + [x; y; z], with
// roty(t) = [[cos t, 0, sin t], [0, 1, 0], [-sin t, 0, cos t]].
//
// V2V4Real files write the LiDAR axes into these slots: file x is forward, file y the height,
// file z lateral, and yaw is the heading (not negated). Ground truth and detections share that
// convention, so geometry computed here is right for both data sets.
//
// Box3D is a plain value. Make() is the validating factory for values that come from outside;
// internal code (a filter state, say) may build a Box3D directly.
#pragma once

#include <Eigen/Core>
#include <array>

#include "cdkf/status.h"

namespace cdkf {

// The bounds Make() puts on a box from outside. A LiDAR sees a few hundred metres and no road
// vehicle is longer than about 30 m; the bounds leave room for world coordinates (UTM northings
// are below 1e7 m) and for any object, and keep every product of a filter, an IoU or a fusion of
// such boxes finite (sizes of 1e6 m made the Kalman filter write negative and NaN sizes).
inline constexpr double kMaxBoxCoordinate = 1e7;  // [m] |x|, |y|, |z|
inline constexpr double kMaxBoxSize = 1e3;        // [m] l, w, h
// The smallest size a box may have in a result file: sizes are written with six decimals, so a
// smaller one would be written as 0.000000 and refused when read back.
inline constexpr double kMinBoxSize = 1e-6;  // [m]
inline constexpr double kMaxBoxYaw = 1e3;    // [rad] |yaw| (any angle, written unwrapped)

struct Box3D {
  double x = 0.0;    // [m] centre of the footprint along x
  double y = 0.0;    // [m] the face of the box at the top of its vertical span [y - h, y]
  double z = 0.0;    // [m] centre of the footprint along z
  double l = 0.0;    // [m] length, along the box's local x axis
  double w = 0.0;    // [m] width, along the box's local z axis
  double h = 0.0;    // [m] height, along y
  double yaw = 0.0;  // [rad] rotation about y (AB3DMOT's ry)

  // Returns the box or an InvalidArgument status naming the first field that is non-finite,
  // outside its bound above or, for l, w and h, not positive.
  static Result<Box3D> Make(double x, double y, double z, double l, double w, double h, double yaw);

  friend bool operator==(const Box3D&, const Box3D&) = default;
};

// The four footprint corners in the (x, z) plane, in the order 3, 2, 1, 0 of the diagram above,
// which is counter-clockwise for (x, z) read as a right-handed 2D frame (AB3DMOT's
// `corners[-5::-1, [0, 2]]`).
std::array<Eigen::Vector2d, 4> FootprintCcw(const Box3D& box);
// The same with cos(box.yaw) and sin(box.yaw) already computed (bit for bit the same corners).
std::array<Eigen::Vector2d, 4> FootprintCcw(const Box3D& box, double cos_yaw, double sin_yaw);

// Footprint area l * w and volume l * w * h, multiplied in AB3DMOT's order (w * l * h).
double FootprintArea(const Box3D& box);
double Volume(const Box3D& box);

// Wraps an angle to [-pi, pi) the way AB3DMOT's within_range does: one shift by 2 pi at most.
// REQUIRES: angle in [-3 pi, 3 pi).
double WrapAngleAb3dmot(double angle);

}  // namespace cdkf
