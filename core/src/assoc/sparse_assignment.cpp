#include "cdkf/assoc/sparse_assignment.h"

#include <algorithm>
#include <cmath>

#include "cdkf/assoc/disjoint_sets.h"
#include "cdkf/check.h"
#include "cdkf/geometry/ciou.h"
#include "cdkf/geometry/grid_index.h"
#include "workspace_access.h"

namespace cdkf {

struct SparseAssignmentWorkspace::Buffers {
  std::vector<int> parent, comp_of_root, comp_of_pair, comp_begin, by_comp;
  std::vector<int> local_row, local_col, rs, cs;
  std::vector<double> cost;  // a component's dense cost matrix, column-major
  std::vector<char> allowed;
  std::vector<Assignment> assigned;
  HungarianWorkspace hungarian;
};

SparseAssignmentWorkspace::SparseAssignmentWorkspace() = default;
SparseAssignmentWorkspace::~SparseAssignmentWorkspace() = default;
SparseAssignmentWorkspace::SparseAssignmentWorkspace(SparseAssignmentWorkspace&&) noexcept =
    default;
SparseAssignmentWorkspace& SparseAssignmentWorkspace::operator=(
    SparseAssignmentWorkspace&&) noexcept = default;

namespace {

using Buffers = WorkspaceAccess::Buffers<SparseAssignmentWorkspace>;

// SparseAssignment with the buffers *ws.
void Solve(int rows, int cols, const std::vector<CandidatePair>& pairs, double missing_cost,
           Buffers* ws, std::vector<Assignment>* out) {
  out->clear();
  if (pairs.empty()) return;
  // Union-find over rows 0..rows-1 and columns rows..rows+cols-1.
  DisjointSets sets(&ws->parent, rows + cols);
  for (const CandidatePair& p : pairs) {
    CDKF_CHECK(p.row >= 0 && p.row < rows && p.col >= 0 && p.col < cols);
    sets.Union(p.row, rows + p.col);
  }
  // Pairs grouped by component (components in order of their first pair, pairs in input order
  // within a component).
  std::vector<int>& comp_begin = ws->comp_begin;
  std::vector<int>& by_comp = ws->by_comp;
  const size_t num_comps = static_cast<size_t>(GroupByRoot(
      static_cast<int>(pairs.size()), rows + cols, [&](int k) { return sets.Find(pairs[k].row); },
      &ws->comp_of_root, &ws->comp_of_pair, &ws->rs, &comp_begin, &by_comp));
  std::vector<int>& local_row = ws->local_row;
  std::vector<int>& local_col = ws->local_col;
  local_row.assign(static_cast<size_t>(rows), -1);
  local_col.assign(static_cast<size_t>(cols), -1);
  for (size_t c = 0; c < num_comps; ++c) {
    const int* comp = by_comp.data() + comp_begin[c];
    const int comp_size = comp_begin[c + 1] - comp_begin[c];
    if (comp_size == 1) {  // the common case in a sparse scene
      out->push_back({pairs[comp[0]].row, pairs[comp[0]].col});
      continue;
    }
    std::vector<int>& rs = ws->rs;
    std::vector<int>& cs = ws->cs;
    rs.clear();
    cs.clear();
    double big = 1;
    for (int k = 0; k < comp_size; ++k) {
      const CandidatePair& p = pairs[comp[k]];
      rs.push_back(p.row);
      cs.push_back(p.col);
      big += 2 * std::abs(p.cost);
    }
    std::sort(rs.begin(), rs.end());
    rs.erase(std::unique(rs.begin(), rs.end()), rs.end());
    std::sort(cs.begin(), cs.end());
    cs.erase(std::unique(cs.begin(), cs.end()), cs.end());
    for (size_t i = 0; i < rs.size(); ++i) local_row[rs[i]] = static_cast<int>(i);
    for (size_t j = 0; j < cs.size(); ++j) local_col[cs[j]] = static_cast<int>(j);
    // The component's dense matrix (column-major, in the workspace).
    const Eigen::Index nr = static_cast<Eigen::Index>(rs.size());
    const Eigen::Index nc = static_cast<Eigen::Index>(cs.size());
    ws->cost.assign(static_cast<size_t>(nr * nc), std::isnan(missing_cost) ? big : missing_cost);
    ws->allowed.assign(static_cast<size_t>(nr * nc), 0);
    Eigen::Map<Eigen::MatrixXd> cost(ws->cost.data(), nr, nc);
    for (int k = 0; k < comp_size; ++k) {
      const CandidatePair& p = pairs[comp[k]];
      cost(local_row[p.row], local_col[p.col]) = p.cost;
      ws->allowed[static_cast<size_t>(local_col[p.col] * nr + local_row[p.row])] = 1;
    }
    LinearSumAssignment(cost, &ws->hungarian, &ws->assigned);
    for (const Assignment& a : ws->assigned)
      if (ws->allowed[static_cast<size_t>(a.col * nr + a.row)])
        out->push_back({rs[a.row], cs[a.col]});
  }
  std::sort(out->begin(), out->end(),
            [](const Assignment& a, const Assignment& b) { return a.row < b.row; });
}

}  // namespace

std::vector<Assignment> SparseAssignment(int rows, int cols,
                                         const std::vector<CandidatePair>& pairs,
                                         double missing_cost) {
  Buffers ws;
  std::vector<Assignment> out;
  Solve(rows, cols, pairs, missing_cost, &ws, &out);
  return out;
}

void SparseAssignment(int rows, int cols, const std::vector<CandidatePair>& pairs,
                      double missing_cost, SparseAssignmentWorkspace* ws,
                      std::vector<Assignment>* out) {
  Solve(rows, cols, pairs, missing_cost, WorkspaceAccess::Of(ws), out);
}

std::vector<CandidatePair> CiouCandidates(const std::vector<Box3D>& rows,
                                          const std::vector<Box3D>& cols, double min_ciou,
                                          bool float_affinity) {
  const std::vector<PreparedBox> pr(rows.begin(), rows.end());
  const std::vector<PreparedBox> pc(cols.begin(), cols.end());
  std::vector<CandidatePair> out;
  CiouCandidates(pr, pc, min_ciou, float_affinity, &out);
  return out;
}

void CiouCandidates(const std::vector<PreparedBox>& rows, const std::vector<PreparedBox>& cols,
                    double min_ciou, bool float_affinity, std::vector<CandidatePair>* out_pairs) {
  std::vector<CandidatePair>& out = *out_pairs;
  out.clear();
  if (rows.empty() || cols.empty()) return;
  auto keep = [&](int r, int c) {
    double v = Ciou3d(rows[r], cols[c]);
    if (float_affinity) v = static_cast<double>(static_cast<float>(v));
    if (v >= min_ciou) out.push_back({r, c, -v});
  };
  // Half footprint diagonal (circumscribed circle) and half 3-D diagonal of a box, prepared.
  double max_bev = 0, max_half = 0;
  bool finite = true;
  for (const PreparedBox& b : cols) {
    max_bev = std::max(max_bev, b.bev_radius);
    max_half = std::max(max_half, b.half_diagonal);
    finite = finite && std::isfinite(b.bev_radius) && std::isfinite(b.half_diagonal);
  }
  const int nr = static_cast<int>(rows.size());
  const int nc = static_cast<int>(cols.size());
  // How far, in units of sqrt(3) (h_a + h_b), a pair with IoU = 0 can be and still pass.
  const double s = min_ciou < 0 ? std::sqrt(-min_ciou) : 0.0;
  if (min_ciou <= -1 || !finite || !(s < 1)) {  // no gate: score every pair
    for (int r = 0; r < nr; ++r)
      for (int c = 0; c < nc; ++c) keep(r, c);
    return;
  }
  const double k = s / (1 - s) * std::sqrt(3.0);
  // The pair's own gate radius (widened a hair so that rounding at the boundary can never drop a
  // passing pair); the exact test is Ciou3d.
  auto within_gate = [&](const PreparedBox& a, int c) {
    const PreparedBox& b = cols[c];
    const double r =
        std::max(a.bev_radius + b.bev_radius, k * (a.half_diagonal + b.half_diagonal)) *
            (1 + 1e-9) +
        1e-9;
    const double dx = a.box.x - b.box.x, dz = a.box.z - b.box.z;
    return !(dx * dx + dz * dz > r * r);  // NaN distances are kept and scored
  };
  if (rows.size() * cols.size() <= 4096) {  // a frame of tens of boxes: test every pair's gate
    for (int r = 0; r < nr; ++r)
      for (int c = 0; c < nc; ++c)
        if (within_gate(rows[r], c)) keep(r, c);
    return;
  }
  std::vector<Eigen::Vector2d> centres;
  centres.reserve(cols.size());
  for (const PreparedBox& b : cols) centres.emplace_back(b.box.x, b.box.z);
  const double cell = std::max({2 * max_bev, 2 * k * max_half, 1e-3});
  const GridIndex grid(centres, cell);
  std::vector<int> near;
  for (int r = 0; r < nr; ++r) {
    const PreparedBox& b = rows[r];
    // Conservative per row: the largest column box bounds both terms.
    const double radius =
        std::max(b.bev_radius + max_bev, k * (b.half_diagonal + max_half)) * (1 + 1e-9) + 1e-9;
    if (!std::isfinite(radius)) {
      for (int c = 0; c < nc; ++c) keep(r, c);
      continue;
    }
    grid.Query(Eigen::Vector2d(b.box.x, b.box.z), radius, &near);
    for (int c : near)
      if (within_gate(b, c)) keep(r, c);
  }
}

}  // namespace cdkf
