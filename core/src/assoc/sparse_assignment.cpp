#include "cdkf/assoc/sparse_assignment.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "cdkf/check.h"
#include "cdkf/geometry/ciou.h"
#include "cdkf/geometry/grid_index.h"

namespace cdkf {

std::vector<Assignment> SparseAssignment(int rows, int cols,
                                         const std::vector<CandidatePair>& pairs,
                                         double missing_cost) {
  std::vector<Assignment> out;
  if (pairs.empty()) return out;
  // Union-find over rows 0..rows-1 and columns rows..rows+cols-1.
  std::vector<int> parent(static_cast<size_t>(rows + cols));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  for (const CandidatePair& p : pairs) {
    CDKF_CHECK(p.row >= 0 && p.row < rows && p.col >= 0 && p.col < cols);
    parent[find(p.row)] = find(rows + p.col);
  }
  // Pairs grouped by component (components in order of their first pair).
  std::vector<int> comp_of_root(parent.size(), -1);
  std::vector<std::vector<const CandidatePair*>> comps;
  for (const CandidatePair& p : pairs) {
    const int r = find(p.row);
    if (comp_of_root[r] < 0) {
      comp_of_root[r] = static_cast<int>(comps.size());
      comps.emplace_back();
    }
    comps[comp_of_root[r]].push_back(&p);
  }
  std::vector<int> local_row(rows, -1), local_col(cols, -1);
  for (const auto& comp : comps) {
    if (comp.size() == 1) {  // the common case in a sparse scene
      out.push_back({comp[0]->row, comp[0]->col});
      continue;
    }
    std::vector<int> rs, cs;
    double big = 1;
    for (const CandidatePair* p : comp) {
      rs.push_back(p->row);
      cs.push_back(p->col);
      big += 2 * std::abs(p->cost);
    }
    std::sort(rs.begin(), rs.end());
    rs.erase(std::unique(rs.begin(), rs.end()), rs.end());
    std::sort(cs.begin(), cs.end());
    cs.erase(std::unique(cs.begin(), cs.end()), cs.end());
    for (size_t i = 0; i < rs.size(); ++i) local_row[rs[i]] = static_cast<int>(i);
    for (size_t j = 0; j < cs.size(); ++j) local_col[cs[j]] = static_cast<int>(j);
    Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(rs.size()),
                                                     static_cast<Eigen::Index>(cs.size()),
                                                     std::isnan(missing_cost) ? big : missing_cost);
    Eigen::MatrixXi allowed = Eigen::MatrixXi::Zero(cost.rows(), cost.cols());
    for (const CandidatePair* p : comp) {
      cost(local_row[p->row], local_col[p->col]) = p->cost;
      allowed(local_row[p->row], local_col[p->col]) = 1;
    }
    for (const Assignment& a : LinearSumAssignment(cost))
      if (allowed(a.row, a.col)) out.push_back({rs[a.row], cs[a.col]});
  }
  std::sort(out.begin(), out.end(), [](const Assignment& a, const Assignment& b) { return a.row < b.row; });
  return out;
}

std::vector<CandidatePair> CiouCandidates(const std::vector<Box3D>& rows,
                                          const std::vector<Box3D>& cols, double min_ciou,
                                          bool float_affinity) {
  std::vector<CandidatePair> out;
  if (rows.empty() || cols.empty()) return out;
  auto keep = [&](int r, int c) {
    double v = Ciou3d(rows[r], cols[c]);
    if (float_affinity) v = static_cast<double>(static_cast<float>(v));
    if (v >= min_ciou) out.push_back({r, c, -v});
  };
  // Half footprint diagonal (circumscribed circle) and half 3-D diagonal of a box.
  auto bev_radius = [](const Box3D& b) { return 0.5 * std::hypot(b.l, b.w); };
  auto half_diag = [](const Box3D& b) { return 0.5 * std::sqrt(b.l * b.l + b.w * b.w + b.h * b.h); };
  double max_bev = 0, max_half = 0;
  bool finite = true;
  for (const Box3D& b : cols) {
    max_bev = std::max(max_bev, bev_radius(b));
    max_half = std::max(max_half, half_diag(b));
    finite = finite && std::isfinite(bev_radius(b)) && std::isfinite(half_diag(b));
  }
  // How far, in units of sqrt(3) (h_a + h_b), a pair with IoU = 0 can be and still pass.
  const double s = min_ciou < 0 ? std::sqrt(-min_ciou) : 0.0;
  if (min_ciou <= -1 || !finite || !(s < 1)) {  // no gate: score every pair
    for (int r = 0; r < static_cast<int>(rows.size()); ++r)
      for (int c = 0; c < static_cast<int>(cols.size()); ++c) keep(r, c);
    return out;
  }
  const double k = s / (1 - s) * std::sqrt(3.0);
  // The pair's own gate radius (widened a hair so that rounding at the boundary can never drop a
  // passing pair); the exact test is Ciou3d.
  std::vector<double> col_bev(cols.size()), col_half(cols.size());
  for (size_t c = 0; c < cols.size(); ++c) {
    col_bev[c] = bev_radius(cols[c]);
    col_half[c] = half_diag(cols[c]);
  }
  auto within_gate = [&](const Box3D& a, double a_bev, double a_half, int c) {
    const double r = std::max(a_bev + col_bev[c], k * (a_half + col_half[c])) * (1 + 1e-9) + 1e-9;
    const double dx = a.x - cols[c].x, dz = a.z - cols[c].z;
    return !(dx * dx + dz * dz > r * r);  // NaN distances are kept and scored
  };
  if (rows.size() * cols.size() <= 4096) {  // a frame of tens of boxes: test every pair's gate
    for (int r = 0; r < static_cast<int>(rows.size()); ++r) {
      const double a_bev = bev_radius(rows[r]), a_half = half_diag(rows[r]);
      for (int c = 0; c < static_cast<int>(cols.size()); ++c)
        if (within_gate(rows[r], a_bev, a_half, c)) keep(r, c);
    }
    return out;
  }
  std::vector<Eigen::Vector2d> centres;
  centres.reserve(cols.size());
  for (const Box3D& b : cols) centres.emplace_back(b.x, b.z);
  const double cell = std::max({2 * max_bev, 2 * k * max_half, 1e-3});
  const GridIndex grid(centres, cell);
  std::vector<int> near;
  for (int r = 0; r < static_cast<int>(rows.size()); ++r) {
    const Box3D& b = rows[r];
    const double a_bev = bev_radius(b), a_half = half_diag(b);
    // Conservative per row: the largest column box bounds both terms.
    const double radius = std::max(a_bev + max_bev, k * (a_half + max_half)) * (1 + 1e-9) + 1e-9;
    if (!std::isfinite(radius)) {
      for (int c = 0; c < static_cast<int>(cols.size()); ++c) keep(r, c);
      continue;
    }
    grid.Query(Eigen::Vector2d(b.x, b.z), radius, &near);
    for (int c : near)
      if (within_gate(b, a_bev, a_half, c)) keep(r, c);
  }
  return out;
}

}  // namespace cdkf
