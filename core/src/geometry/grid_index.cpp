#include "cdkf/geometry/grid_index.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "cdkf/check.h"

namespace cdkf {

namespace {

constexpr double kMaxCells = 1e15;  // |coordinate / cell| beyond this is an outlier
// A query spanning more cells than this tests every point instead.
constexpr double kMaxQueryCells = 4096;

bool CellOf(const Eigen::Vector2d& p, double cell, int64_t* ix, int64_t* iz) {
  const double fx = std::floor(p.x() / cell), fz = std::floor(p.y() / cell);
  if (!(std::abs(fx) < kMaxCells) || !(std::abs(fz) < kMaxCells)) return false;  // also NaN
  *ix = static_cast<int64_t>(fx);
  *iz = static_cast<int64_t>(fz);
  return true;
}

}  // namespace

GridIndex::GridIndex(const std::vector<Eigen::Vector2d>& points, double cell)
    : points_(points), cell_(cell) {
  CDKF_CHECK(cell > 0 && std::isfinite(cell));
  struct Keyed {
    int64_t ix, iz;
    int index;
  };
  std::vector<Keyed> keyed;
  keyed.reserve(points.size());
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    int64_t ix = 0, iz = 0;
    if (CellOf(points[i], cell, &ix, &iz)) {
      keyed.push_back({ix, iz, i});
    } else {
      outliers_.push_back(i);
    }
  }
  std::sort(keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) {
    return std::tie(a.ix, a.iz, a.index) < std::tie(b.ix, b.iz, b.index);
  });
  order_.reserve(keyed.size());
  for (size_t k = 0; k < keyed.size(); ++k) {
    if (k == 0 || keyed[k].ix != keyed[k - 1].ix || keyed[k].iz != keyed[k - 1].iz) {
      cells_.push_back({keyed[k].ix, keyed[k].iz, static_cast<int>(k), static_cast<int>(k)});
    }
    order_.push_back(keyed[k].index);
    cells_.back().end = static_cast<int>(k) + 1;
  }
}

void GridIndex::Query(const Eigen::Vector2d& q, double radius, std::vector<int>* out) const {
  out->clear();
  if (!(radius >= 0)) return;
  const double r2 = radius * radius;
  auto test = [&](int j) {
    if ((points_[j] - q).squaredNorm() <= r2) out->push_back(j);
  };
  const double span = std::ceil(radius / cell_) * 2 + 1;
  int64_t ix0 = 0, iz0 = 0, ix1 = 0, iz1 = 0;
  const bool in_grid = CellOf(q - Eigen::Vector2d(radius, radius), cell_, &ix0, &iz0) &&
                       CellOf(q + Eigen::Vector2d(radius, radius), cell_, &ix1, &iz1);
  if (!in_grid || !(span * span <= kMaxQueryCells) ||
      static_cast<double>(ix1 - ix0 + 1) * static_cast<double>(iz1 - iz0 + 1) >
          static_cast<double>(cells_.size()) * 4) {
    // A huge radius (or a query point far out): testing every point is cheaper and exact.
    for (int j = 0; j < size(); ++j) test(j);
    return;
  }
  for (int64_t ix = ix0; ix <= ix1; ++ix) {
    // Cells of one ix are contiguous in cells_: find the first with iz >= iz0 and walk.
    auto it = std::lower_bound(cells_.begin(), cells_.end(), std::make_pair(ix, iz0),
                               [](const Cell& c, const std::pair<int64_t, int64_t>& k) {
                                 return std::tie(c.ix, c.iz) < std::tie(k.first, k.second);
                               });
    for (; it != cells_.end() && it->ix == ix && it->iz <= iz1; ++it)
      for (int k = it->begin; k < it->end; ++k) test(order_[k]);
  }
  for (int j : outliers_) test(j);
  std::sort(out->begin(), out->end());
}

}  // namespace cdkf
