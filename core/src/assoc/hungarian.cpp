#include "cdkf/assoc/hungarian.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <numeric>

#include "cdkf/check.h"
#include "workspace_access.h"

namespace cdkf {

struct HungarianWorkspace::Buffers {
  std::vector<double> cost, u, v, shortest_path_costs;
  std::vector<int64_t> path, col4row, row4col, remaining, order;
  std::vector<char> sr, sc;
};

HungarianWorkspace::HungarianWorkspace() = default;
HungarianWorkspace::~HungarianWorkspace() = default;
HungarianWorkspace::HungarianWorkspace(HungarianWorkspace&&) noexcept = default;
HungarianWorkspace& HungarianWorkspace::operator=(HungarianWorkspace&&) noexcept = default;

namespace {

using Buffers = WorkspaceAccess::Buffers<HungarianWorkspace>;

constexpr double kInf = std::numeric_limits<double>::infinity();

// One shortest augmenting path from free row `i` (SciPy's augmenting_path). `cost` is row-major
// nr x nc with nr <= nc. Returns the sink column.
int64_t AugmentingPath(int64_t nc, const std::vector<double>& cost, std::vector<double>& u,
                       std::vector<double>& v, std::vector<int64_t>& path,
                       const std::vector<int64_t>& row4col,
                       std::vector<double>& shortest_path_costs, int64_t i, std::vector<char>& sr,
                       std::vector<char>& sc, std::vector<int64_t>& remaining, double* p_min_val) {
  double min_val = 0;
  int64_t num_remaining = nc;
  // Filled in reverse so that a constant cost matrix yields the identity (SciPy #11602).
  for (int64_t it = 0; it < nc; ++it) remaining[it] = nc - it - 1;
  std::fill(sr.begin(), sr.end(), 0);
  std::fill(sc.begin(), sc.end(), 0);
  std::fill(shortest_path_costs.begin(), shortest_path_costs.end(), kInf);

  int64_t sink = -1;
  while (sink == -1) {
    int64_t index = -1;
    double lowest = kInf;
    sr[i] = 1;
    for (int64_t it = 0; it < num_remaining; ++it) {
      const int64_t j = remaining[it];
      const double r = min_val + cost[i * nc + j] - u[i] - v[j];
      if (r < shortest_path_costs[j]) {
        path[j] = i;
        shortest_path_costs[j] = r;
      }
      // On ties prefer a column that ends the path (a free column).
      if (shortest_path_costs[j] < lowest ||
          (shortest_path_costs[j] == lowest && row4col[j] == -1)) {
        lowest = shortest_path_costs[j];
        index = it;
      }
    }
    min_val = lowest;
    CDKF_CHECK(min_val != kInf);  // finite costs are always feasible
    const int64_t j = remaining[index];
    if (row4col[j] == -1) {
      sink = j;
    } else {
      i = row4col[j];
    }
    sc[j] = 1;
    remaining[index] = remaining[--num_remaining];
  }
  *p_min_val = min_val;
  return sink;
}

// LinearSumAssignment with the buffers *ws.
void Solve(const Eigen::Ref<const Eigen::MatrixXd>& cost_in, Buffers* ws,
           std::vector<Assignment>* out) {
  out->clear();
  int64_t nr = cost_in.rows();
  int64_t nc = cost_in.cols();
  if (nr == 0 || nc == 0) return;
  CDKF_CHECK(cost_in.allFinite());

  // Tall matrices are transposed, as SciPy does.
  const bool transpose = nc < nr;
  std::vector<double>& cost = ws->cost;
  cost.resize(static_cast<size_t>(nr * nc));
  if (transpose) {
    for (int64_t i = 0; i < nr; ++i)
      for (int64_t j = 0; j < nc; ++j) cost[j * nr + i] = cost_in(i, j);
    std::swap(nr, nc);
  } else {
    for (int64_t i = 0; i < nr; ++i)
      for (int64_t j = 0; j < nc; ++j) cost[i * nc + j] = cost_in(i, j);
  }

  std::vector<double>& u = ws->u;
  std::vector<double>& v = ws->v;
  std::vector<double>& shortest_path_costs = ws->shortest_path_costs;
  std::vector<int64_t>& path = ws->path;
  std::vector<int64_t>& col4row = ws->col4row;
  std::vector<int64_t>& row4col = ws->row4col;
  std::vector<int64_t>& remaining = ws->remaining;
  std::vector<char>& sr = ws->sr;
  std::vector<char>& sc = ws->sc;
  u.assign(nr, 0);
  v.assign(nc, 0);
  shortest_path_costs.assign(nc, 0);
  path.assign(nc, -1);
  col4row.assign(nr, -1);
  row4col.assign(nc, -1);
  remaining.assign(nc, 0);
  sr.assign(nr, 0);
  sc.assign(nc, 0);

  for (int64_t cur_row = 0; cur_row < nr; ++cur_row) {
    double min_val = 0;
    const int64_t sink = AugmentingPath(nc, cost, u, v, path, row4col, shortest_path_costs, cur_row,
                                        sr, sc, remaining, &min_val);
    // Update the dual variables.
    u[cur_row] += min_val;
    for (int64_t i = 0; i < nr; ++i) {
      if (sr[i] && i != cur_row) u[i] += min_val - shortest_path_costs[col4row[i]];
    }
    for (int64_t j = 0; j < nc; ++j) {
      if (sc[j]) v[j] -= min_val - shortest_path_costs[j];
    }
    // Augment the previous solution along the path.
    int64_t j = sink;
    while (true) {
      const int64_t i = path[j];
      row4col[j] = i;
      std::swap(col4row[i], j);
      if (i == cur_row) break;
    }
  }

  out->reserve(nr);
  if (transpose) {
    // Rows of the original are the columns here; report sorted by original row.
    std::vector<int64_t>& order = ws->order;
    order.resize(nr);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](int64_t a, int64_t b) { return col4row[a] < col4row[b]; });
    for (int64_t k : order) out->push_back({static_cast<int>(col4row[k]), static_cast<int>(k)});
  } else {
    for (int64_t i = 0; i < nr; ++i)
      out->push_back({static_cast<int>(i), static_cast<int>(col4row[i])});
  }
}

}  // namespace

std::vector<Assignment> LinearSumAssignment(const Eigen::MatrixXd& cost_in) {
  Buffers ws;
  std::vector<Assignment> out;
  Solve(cost_in, &ws, &out);
  return out;
}

void LinearSumAssignment(const Eigen::Ref<const Eigen::MatrixXd>& cost_in, HungarianWorkspace* ws,
                         std::vector<Assignment>* out) {
  Solve(cost_in, WorkspaceAccess::Of(ws), out);
}

}  // namespace cdkf
