// Overlap measures between oriented 3D boxes, with AB3DMOT's box geometry (see box.h): the
// footprint is a rotated rectangle in the (x, z) plane and the vertical extent is [y - h, y].
//
// These functions are total: disjoint boxes give IoU 0, a degenerate union or hull gives 0 for
// that term, and no input of finite values yields NaN. Identical boxes give IoU and GIoU of
// exactly 1. AB3DMOT's own polygon clipper (strict inside test, line-line intersection) divides
// by ~0 on coincident or nearly coincident edges; this one keeps vertices on the clip line and
// places crossings along the clipped segment, so boxes equal up to rounding (or turned by pi)
// still give IoU ~1. On boxes in general position both give the same polygon.
// Pure functions, safe to call from any thread.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "cdkf/geometry/box.h"

namespace cdkf {

// Tolerances of the geometry module, in one place.
struct GeometryTolerances {
  // Areas and volumes at or below this are treated as empty. [m^2] / [m^3]
  static constexpr double kMinMeasure = 0.0;
};

// Area of the intersection of two boxes' footprints. [m^2]
double FootprintIntersectionArea(const Box3D& a, const Box3D& b);

// Overlap of the vertical extents [y - h, y]. [m]
double VerticalOverlap(const Box3D& a, const Box3D& b);
// Extent of the union of the vertical spans (from the lowest bottom to the highest top). [m]
double VerticalHull(const Box3D& a, const Box3D& b);

// 3D intersection over union, in [0, 1]. AB3DMOT's `iou(a, b, 'iou_3d')`.
double Iou3d(const Box3D& a, const Box3D& b);

// 3D generalized IoU, in [-1, 1]: IoU - (C - U) / C with C the volume of the convex hull of both
// footprints times the vertical hull. AB3DMOT's `iou(a, b, 'giou_3d')`.
double Giou3d(const Box3D& a, const Box3D& b);

// A box with the per-box terms of the overlap measures computed once, for scoring one box
// against many (association, cross-agent matching). The functions on prepared boxes give the
// same values, bit for bit, as those on the boxes themselves.
struct PreparedBox {
  Box3D box;
  double cos_yaw = 1.0, sin_yaw = 0.0;       // of box.yaw
  std::array<Eigen::Vector2d, 4> footprint;  // FootprintCcw(box)
  double bev_radius = 0.0;     // [m] half the footprint diagonal (circumscribed circle)
  double half_diagonal = 0.0;  // [m] half the 3-D diagonal
  double volume = 0.0;         // [m^3] Volume(box)
  double aspect = 0.0;         // [rad] atan2(l, w), the footprint aspect angle of CIoU
  double max_abs = 0.0;        // largest |x|, |y|, |z|, |l|, |w|, |h| (NaN fields skipped)

  PreparedBox() = default;
  explicit PreparedBox(const Box3D& b);
};

// Iou3d(a.box, b.box).
double Iou3d(const PreparedBox& a, const PreparedBox& b);
// Giou3d(a.box, b.box), bit for bit, without a heap allocation.
double Giou3d(const PreparedBox& a, const PreparedBox& b);

// Bird's-eye-view (footprint) IoU, in [0, 1].
double IouBev(const Box3D& a, const Box3D& b);

// Polygon helpers, exposed for tests.
// Clips `subject` by the convex counter-clockwise polygon `clip` (Sutherland-Hodgman).
std::vector<Eigen::Vector2d> ClipConvexPolygon(const std::vector<Eigen::Vector2d>& subject,
                                               const std::vector<Eigen::Vector2d>& clip);
// Absolute shoelace area of a simple polygon.
double PolygonArea(const std::vector<Eigen::Vector2d>& polygon);
// Area of the convex hull of a point set (Andrew's monotone chain).
double ConvexHullArea(std::vector<Eigen::Vector2d> points);

// Axis-aligned 2D image box overlap (KITTI devkit's boxoverlap): intersection over union, or with
// `over_first` intersection over the first box's area. 0 when the boxes do not overlap.
double ImageBoxOverlap(double ax1, double ay1, double ax2, double ay2, double bx1, double by1,
                       double bx2, double by2, bool over_first);

}  // namespace cdkf
