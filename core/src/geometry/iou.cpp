#include "cdkf/geometry/iou.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace cdkf {

namespace {

using Vec2 = Eigen::Vector2d;

// Twice the signed area of the triangle (a, b, p): > 0 when p is left of the directed line a->b.
double Cross(const Vec2& a, const Vec2& b, const Vec2& p) {
  return (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
}

// The point where segment s->e crosses the clip line, from the signed distances d_s >= 0 > d_e
// (or the reverse) of its ends. Unlike the line-line formula of AB3DMOT's computeIntersection,
// this never divides by a near-zero cross product when the segment is almost parallel to the
// clip edge (boxes equal up to rounding, or turned by pi), and the point stays on the segment.
Vec2 SegmentCrossing(const Vec2& s, const Vec2& e, double d_s, double d_e) {
  const double t = d_s / (d_s - d_e);  // d_s and d_e have opposite signs, so |d_s - d_e| > 0
  return s + (e - s) * t;
}

// A polygon of at most kCap vertices on the stack: the clip of one footprint by another (each
// of the 4 clip edges can at most double the vertex count, so 4 * 2^4 bounds it) without a heap
// allocation per pair. Same arithmetic, in the same order, as ClipConvexPolygon / PolygonArea.
struct SmallPolygon {
  static constexpr int kCap = 64;
  std::array<Vec2, kCap> v;
  int n = 0;
  void push_back(const Vec2& p) { v[static_cast<size_t>(n++)] = p; }
};

double ClippedFootprintArea(const std::array<Vec2, 4>& subject, const std::array<Vec2, 4>& clip) {
  SmallPolygon buf[2];
  SmallPolygon* output = &buf[0];
  SmallPolygon* input = &buf[1];
  for (const Vec2& p : subject) output->push_back(p);
  Vec2 cp1 = clip.back();
  for (const Vec2& cp2 : clip) {
    if (output->n == 0) break;
    std::swap(input, output);
    output->n = 0;
    Vec2 s = input->v[static_cast<size_t>(input->n - 1)];
    double d_s = Cross(cp1, cp2, s);
    for (int k = 0; k < input->n; ++k) {
      const Vec2& e = input->v[static_cast<size_t>(k)];
      const double d_e = Cross(cp1, cp2, e);
      if (d_e >= 0.0) {
        if (d_s < 0.0) output->push_back(SegmentCrossing(s, e, d_s, d_e));
        output->push_back(e);
      } else if (d_s >= 0.0) {
        output->push_back(SegmentCrossing(s, e, d_s, d_e));
      }
      s = e;
      d_s = d_e;
    }
    cp1 = cp2;
  }
  const int n = output->n;
  if (n < 3) return 0.0;
  double twice = 0.0;
  for (int i = 0; i < n; ++i) {
    const Vec2& p = output->v[static_cast<size_t>(i)];
    const Vec2& q = output->v[static_cast<size_t>((i + 1) % n)];
    twice += p.x() * q.y() - q.x() * p.y();
  }
  const double area = std::abs(twice) / 2.0;
  return std::isfinite(area) ? area : 0.0;
}

}  // namespace

std::vector<Vec2> ClipConvexPolygon(const std::vector<Vec2>& subject,
                                    const std::vector<Vec2>& clip) {
  std::vector<Vec2> output = subject;
  if (clip.empty()) return output;
  Vec2 cp1 = clip.back();
  for (const Vec2& cp2 : clip) {
    if (output.empty()) break;
    const std::vector<Vec2> input = std::move(output);
    output.clear();
    Vec2 s = input.back();
    // Non-strict inside test: a vertex on the clip line is kept, so coincident edges need no
    // crossing point at all.
    double d_s = Cross(cp1, cp2, s);
    for (const Vec2& e : input) {
      const double d_e = Cross(cp1, cp2, e);
      if (d_e >= 0.0) {
        if (d_s < 0.0) output.push_back(SegmentCrossing(s, e, d_s, d_e));
        output.push_back(e);
      } else if (d_s >= 0.0) {
        output.push_back(SegmentCrossing(s, e, d_s, d_e));
      }
      s = e;
      d_s = d_e;
    }
    cp1 = cp2;
  }
  return output;
}

namespace {

// PolygonArea of polygon[0, n).
double AreaOf(const Vec2* polygon, size_t n) {
  if (n < 3) return 0.0;
  double twice = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const Vec2& p = polygon[i];
    const Vec2& q = polygon[(i + 1) % n];
    twice += p.x() * q.y() - q.x() * p.y();
  }
  const double area = std::abs(twice) / 2.0;
  return std::isfinite(area) ? area : 0.0;
}

// ConvexHullArea of points[0, n), which it sorts; `hull` has room for 2 n points.
double HullAreaOf(Vec2* points, size_t n, Vec2* hull) {
  if (n < 3) return 0.0;
  std::sort(points, points + n, [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  size_t k = 0;
  for (size_t i = 0; i < n; ++i) {  // lower hull
    const Vec2& p = points[i];
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], p) <= 0.0) --k;
    hull[k++] = p;
  }
  for (size_t i = n - 1, t = k + 1; i > 0; --i) {  // upper hull
    const Vec2& p = points[i - 1];
    while (k >= t && Cross(hull[k - 2], hull[k - 1], p) <= 0.0) --k;
    hull[k++] = p;
  }
  return AreaOf(hull, k > 0 ? k - 1 : 0);
}

}  // namespace

double PolygonArea(const std::vector<Vec2>& polygon) {
  return AreaOf(polygon.data(), polygon.size());
}

double ConvexHullArea(std::vector<Vec2> points) {
  std::vector<Vec2> hull(2 * points.size());
  return HullAreaOf(points.data(), points.size(), hull.data());
}

double FootprintIntersectionArea(const Box3D& a, const Box3D& b) {
  return ClippedFootprintArea(FootprintCcw(a), FootprintCcw(b));
}

double VerticalOverlap(const Box3D& a, const Box3D& b) {
  const double top = std::min(a.y, b.y);
  const double bottom = std::max(a.y - a.h, b.y - b.h);
  return std::max(0.0, top - bottom);
}

double VerticalHull(const Box3D& a, const Box3D& b) {
  const double top = std::max(a.y, b.y);
  const double bottom = std::min(a.y - a.h, b.y - b.h);
  return std::max(0.0, top - bottom);
}

namespace {

struct Overlap3d {
  double inter = 0.0;  // [m^3]
  double uni = 0.0;    // [m^3]
};

// True when the footprints' circumscribed circles are apart, so the footprints cannot meet.
bool FootprintsApart(const Box3D& a, const Box3D& b) {
  const double ra = 0.5 * std::hypot(a.l, a.w);
  const double rb = 0.5 * std::hypot(b.l, b.w);
  const double dx = a.x - b.x;
  const double dz = a.z - b.z;
  const double r = ra + rb;
  return dx * dx + dz * dz > r * r * (1 + 1e-9);
}

Overlap3d ComputeOverlap3d(const Box3D& a, const Box3D& b) {
  Overlap3d o;
  // Boxes apart (the common case when scoring all pairs of a frame) skip the polygon clip; the
  // clip would give an empty polygon, so the result is the same exact 0.
  const double vertical = VerticalOverlap(a, b);
  const double area =
      (vertical > 0.0 && !FootprintsApart(a, b)) ? FootprintIntersectionArea(a, b) : 0.0;
  o.inter = area * vertical;
  o.uni = Volume(a) + Volume(b) - o.inter;
  return o;
}

double SafeRatio(double num, double den) {
  if (!(den > GeometryTolerances::kMinMeasure) || !std::isfinite(num)) return 0.0;
  const double r = num / den;
  return std::isfinite(r) ? r : 0.0;
}

bool Identical(const Box3D& a, const Box3D& b) { return a == b && Volume(a) > 0.0; }

}  // namespace

PreparedBox::PreparedBox(const Box3D& b)
    : box(b), cos_yaw(std::cos(b.yaw)), sin_yaw(std::sin(b.yaw)) {
  footprint = FootprintCcw(b, cos_yaw, sin_yaw);
  bev_radius = 0.5 * std::hypot(b.l, b.w);
  half_diagonal = 0.5 * std::sqrt(b.l * b.l + b.w * b.w + b.h * b.h);
  volume = Volume(b);
  aspect = std::atan2(b.l, b.w);
  for (double v : {b.x, b.y, b.z, b.l, b.w, b.h}) max_abs = std::max(max_abs, std::abs(v));
}

namespace {

// ComputeOverlap3d with the per-box terms taken from the prepared boxes.
Overlap3d ComputeOverlap3d(const PreparedBox& pa, const PreparedBox& pb) {
  const Box3D& a = pa.box;
  const Box3D& b = pb.box;
  const double vertical = VerticalOverlap(a, b);
  bool apart = false;
  if (vertical > 0.0) {
    const double dx = a.x - b.x;
    const double dz = a.z - b.z;
    const double r = pa.bev_radius + pb.bev_radius;
    apart = dx * dx + dz * dz > r * r * (1 + 1e-9);
  }
  const double area =
      (vertical > 0.0 && !apart) ? ClippedFootprintArea(pa.footprint, pb.footprint) : 0.0;
  Overlap3d o;
  o.inter = area * vertical;
  o.uni = pa.volume + pb.volume - o.inter;
  return o;
}

}  // namespace

double Iou3d(const PreparedBox& pa, const PreparedBox& pb) {
  if (pa.box == pb.box && pa.volume > 0.0) return 1.0;
  const Overlap3d o = ComputeOverlap3d(pa, pb);
  return std::clamp(SafeRatio(o.inter, o.uni), 0.0, 1.0);
}

double Iou3d(const Box3D& a, const Box3D& b) {
  if (Identical(a, b)) return 1.0;
  const Overlap3d o = ComputeOverlap3d(a, b);
  return std::clamp(SafeRatio(o.inter, o.uni), 0.0, 1.0);
}

double Giou3d(const PreparedBox& pa, const PreparedBox& pb) {
  if (pa.box == pb.box && pa.volume > 0.0) return 1.0;
  const Overlap3d o = ComputeOverlap3d(pa, pb);
  const double iou = std::clamp(SafeRatio(o.inter, o.uni), 0.0, 1.0);
  // The hull of the 8 footprint corners, on the stack.
  std::array<Vec2, 8> all;
  std::copy(pa.footprint.begin(), pa.footprint.end(), all.begin());
  std::copy(pb.footprint.begin(), pb.footprint.end(), all.begin() + 4);
  std::array<Vec2, 16> hull_buf;
  const double hull =
      HullAreaOf(all.data(), all.size(), hull_buf.data()) * VerticalHull(pa.box, pb.box);
  const double penalty = std::clamp(SafeRatio(hull - o.uni, hull), 0.0, 1.0);
  return iou - penalty;
}

// The prepared boxes carry the same footprints, volumes and radii (bit for bit), so this is the
// same arithmetic in the same order.
double Giou3d(const Box3D& a, const Box3D& b) { return Giou3d(PreparedBox(a), PreparedBox(b)); }

double IouBev(const Box3D& a, const Box3D& b) {
  if (Identical(a, b)) return 1.0;
  const double inter = FootprintIntersectionArea(a, b);
  return std::clamp(SafeRatio(inter, FootprintArea(a) + FootprintArea(b) - inter), 0.0, 1.0);
}

double ImageBoxOverlap(double ax1, double ay1, double ax2, double ay2, double bx1, double by1,
                       double bx2, double by2, bool over_first) {
  const double w = std::min(ax2, bx2) - std::max(ax1, bx1);
  const double h = std::min(ay2, by2) - std::max(ay1, by1);
  if (w <= 0.0 || h <= 0.0) return 0.0;
  const double inter = w * h;
  const double a_area = (ax2 - ax1) * (ay2 - ay1);
  const double b_area = (bx2 - bx1) * (by2 - by1);
  return over_first ? SafeRatio(inter, a_area) : SafeRatio(inter, a_area + b_area - inter);
}

}  // namespace cdkf
