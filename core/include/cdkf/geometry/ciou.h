// 3D Complete IoU (CIoU, Zheng et al., "Enhancing Geometric Factors in Model Learning and
// Inference for Object Detection and Instance Segmentation") for oriented boxes in AB3DMOT's box
// convention (box.h):
//
//   CIoU(a, b) = IoU3D(a, b) - rho^2 / c^2 - alpha * v
//
//   rho    distance between the two box centres in 3D (the vertical centre of a Box3D is y - h/2)
//   c      diagonal of the smallest axis-aligned box (in the Box3D x, y, z axes) enclosing the
//          corners of both boxes
//   v      (4 / pi^2) * (atan(l_a / w_a) - atan(l_b / w_b))^2, the footprint aspect-ratio term
//   alpha  v / ((1 - IoU) + v), and 0 when v == 0
//
// CIoU lies in (-2, 1]; it is 1 exactly for identical boxes, symmetric, never above IoU3D, and
// falls as the centres move apart even when the boxes no longer overlap (which makes it usable
// as an association affinity for distant pairs). Total: never NaN for finite input, degenerate
// boxes give a finite value. Pure function; thread-safe.
#pragma once

#include "cdkf/geometry/box.h"
#include "cdkf/geometry/iou.h"

namespace cdkf {

double Ciou3d(const Box3D& a, const Box3D& b);
// Ciou3d(a.box, b.box), bit for bit, without recomputing the per-box terms.
double Ciou3d(const PreparedBox& a, const PreparedBox& b);

}  // namespace cdkf
