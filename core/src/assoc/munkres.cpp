#include "cdkf/assoc/munkres.h"

#include <algorithm>
#include <cstdint>

#include "cdkf/assoc/disjoint_sets.h"
#include "workspace_access.h"

namespace cdkf {

namespace {

// State of one solve, named after munkres.py's members.
class MunkresSolver {
 public:
  explicit MunkresSolver(const std::vector<std::vector<double>>& cost) {
    rows_ = static_cast<int>(cost.size());
    cols_ = rows_ > 0 ? static_cast<int>(cost[0].size()) : 0;
    n_ = std::max(rows_, cols_);
    c_.assign(static_cast<size_t>(n_) * n_, 0.0);  // pad_matrix pads with 0
    for (int i = 0; i < rows_; ++i)
      for (int j = 0; j < cols_; ++j) at(i, j) = cost[i][j];
    marked_.assign(static_cast<size_t>(n_) * n_, 0);
    row_covered_.assign(n_, 0);
    col_covered_.assign(n_, 0);
    path_.assign(static_cast<size_t>(2 * n_) * 2, 0);
  }

  std::vector<Assignment> Solve() {
    if (rows_ == 0 || cols_ == 0) return {};
    int step = 1;
    while (true) {
      switch (step) {
        case 1:
          step = Step1();
          break;
        case 2:
          step = Step2();
          break;
        case 3:
          step = Step3();
          break;
        case 4:
          step = Step4();
          break;
        case 5:
          step = Step5();
          break;
        case 6:
          step = Step6();
          break;
        default: {
          std::vector<Assignment> out;
          for (int i = 0; i < rows_; ++i)
            for (int j = 0; j < cols_; ++j)
              if (mark(i, j) == 1) out.push_back({i, j});
          return out;
        }
      }
    }
  }

 private:
  double& at(int i, int j) { return c_[static_cast<size_t>(i) * n_ + j]; }
  int8_t& mark(int i, int j) { return marked_[static_cast<size_t>(i) * n_ + j]; }
  int& path(int k, int c) { return path_[static_cast<size_t>(k) * 2 + c]; }

  // Subtract each row's minimum from the row.
  int Step1() {
    for (int i = 0; i < n_; ++i) {
      double minval = at(i, 0);
      for (int j = 1; j < n_; ++j) minval = std::min(minval, at(i, j));
      for (int j = 0; j < n_; ++j) at(i, j) -= minval;
    }
    return 2;
  }

  // Star each zero with no starred zero in its row or column.
  int Step2() {
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j)
        if (at(i, j) == 0 && !col_covered_[j] && !row_covered_[i]) {
          mark(i, j) = 1;
          col_covered_[j] = 1;
          row_covered_[i] = 1;
        }
    ClearCovers();
    return 3;
  }

  // Cover starred columns; done when all n are covered.
  int Step3() {
    int count = 0;
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j)
        if (mark(i, j) == 1) {
          col_covered_[j] = 1;
          ++count;
        }
    return count >= n_ ? 7 : 4;
  }

  // Prime uncovered zeros until one has no star in its row.
  int Step4() {
    while (true) {
      int row = -1, col = -1;
      FindAZero(&row, &col);
      if (row < 0) return 6;
      mark(row, col) = 2;
      const int star_col = FindStarInRow(row);
      if (star_col >= 0) {
        row_covered_[row] = 1;
        col_covered_[star_col] = 0;
      } else {
        z0_r_ = row;
        z0_c_ = col;
        return 5;
      }
    }
  }

  // Alternate primes and stars along a path and flip them.
  int Step5() {
    int count = 0;
    path(count, 0) = z0_r_;
    path(count, 1) = z0_c_;
    while (true) {
      const int row = FindStarInCol(path(count, 1));
      if (row < 0) break;
      ++count;
      path(count, 0) = row;
      path(count, 1) = path(count - 1, 1);
      const int col = FindPrimeInRow(path(count, 0));
      ++count;
      path(count, 0) = path(count - 1, 0);
      path(count, 1) = col;
    }
    for (int k = 0; k <= count; ++k) {
      int8_t& m = mark(path(k, 0), path(k, 1));
      m = (m == 1) ? 0 : 1;
    }
    ClearCovers();
    for (auto& m : marked_)
      if (m == 2) m = 0;
    return 3;
  }

  // Add the smallest uncovered value to covered rows, subtract it from uncovered columns.
  int Step6() {
    const double minval = FindSmallest();
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j) {
        if (row_covered_[i]) at(i, j) += minval;
        if (!col_covered_[j]) at(i, j) -= minval;
      }
    return 4;
  }

  double FindSmallest() {
    double minval = 9223372036854775807.0;  // sys.maxsize
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j)
        if (!row_covered_[i] && !col_covered_[j] && minval > at(i, j)) minval = at(i, j);
    return minval;
  }

  // munkres.py's __find_a_zero scans the first row that holds an uncovered zero to its end, so
  // it returns the *last* uncovered zero of that row.
  void FindAZero(int* row, int* col) {
    for (int i = 0; i < n_; ++i) {
      if (row_covered_[i]) continue;
      for (int j = 0; j < n_; ++j)
        if (at(i, j) == 0 && !col_covered_[j]) {
          *row = i;
          *col = j;
        }
      if (*row >= 0) return;
    }
  }

  int FindStarInRow(int row) {
    for (int j = 0; j < n_; ++j)
      if (mark(row, j) == 1) return j;
    return -1;
  }
  int FindStarInCol(int col) {
    for (int i = 0; i < n_; ++i)
      if (mark(i, col) == 1) return i;
    return -1;
  }
  int FindPrimeInRow(int row) {
    for (int j = 0; j < n_; ++j)
      if (mark(row, j) == 2) return j;
    return -1;
  }
  void ClearCovers() {
    std::fill(row_covered_.begin(), row_covered_.end(), 0);
    std::fill(col_covered_.begin(), col_covered_.end(), 0);
  }

  int rows_ = 0, cols_ = 0, n_ = 0;
  int z0_r_ = 0, z0_c_ = 0;
  std::vector<double> c_;
  std::vector<int8_t> marked_;
  std::vector<char> row_covered_, col_covered_;
  std::vector<int> path_;
};

}  // namespace

std::vector<Assignment> MunkresAssignment(const std::vector<std::vector<double>>& cost) {
  return MunkresSolver(cost).Solve();
}

}  // namespace cdkf

namespace cdkf {

struct GatedMunkresWorkspace::Buffers {
  std::vector<int> parent, edges_of, pos, comp_rows, comp_cols;
  std::vector<std::vector<double>> sub;
  std::vector<std::vector<int>> sub_edge;
};

GatedMunkresWorkspace::GatedMunkresWorkspace() = default;
GatedMunkresWorkspace::~GatedMunkresWorkspace() = default;
GatedMunkresWorkspace::GatedMunkresWorkspace(GatedMunkresWorkspace&&) noexcept = default;
GatedMunkresWorkspace& GatedMunkresWorkspace::operator=(GatedMunkresWorkspace&&) noexcept = default;

namespace {

using Buffers = WorkspaceAccess::Buffers<GatedMunkresWorkspace>;

// GatedMunkresAssignment with the buffers *ws.
void SolveGated(int rows, int cols, const std::vector<GatedEdge>& allowed, double gate_cost,
                Buffers* ws, std::vector<int>* chosen) {
  std::vector<int>& out = *chosen;
  out.clear();
  if (rows == 0 || cols == 0 || allowed.empty()) return;
  // Union-find over rows [0, rows) and columns [rows, rows + cols).
  const int n = rows + cols;
  DisjointSets sets(&ws->parent, n);
  for (const GatedEdge& e : allowed) sets.Union(e.row, rows + e.col);
  std::vector<int>& edges_of = ws->edges_of;  // allowed pairs per component root
  edges_of.assign(n, 0);
  for (const GatedEdge& e : allowed) ++edges_of[sets.Find(e.row)];

  // Most components of a frame are one ground-truth box and one tracker box with one allowed
  // pair: that pair is the component's assignment.
  bool larger = false;
  for (size_t k = 0; k < allowed.size(); ++k) {
    if (edges_of[sets.Find(allowed[k].row)] == 1) {
      out.push_back(static_cast<int>(k));
    } else {
      larger = true;
    }
  }
  if (larger) {
    // Each larger component as a dense Munkres problem over its rows and columns in index order.
    std::vector<int>& pos = ws->pos;
    pos.resize(n);
    std::vector<int>& comp_rows = ws->comp_rows;
    std::vector<int>& comp_cols = ws->comp_cols;
    std::vector<std::vector<double>>& sub = ws->sub;
    std::vector<std::vector<int>>& sub_edge = ws->sub_edge;
    for (int c = 0; c < n; ++c) {
      if (edges_of[c] < 2) continue;
      comp_rows.clear();
      comp_cols.clear();
      for (int i = 0; i < rows; ++i)
        if (sets.Find(i) == c) {
          pos[i] = static_cast<int>(comp_rows.size());
          comp_rows.push_back(i);
        }
      for (int j = 0; j < cols; ++j)
        if (sets.Find(rows + j) == c) {
          pos[rows + j] = static_cast<int>(comp_cols.size());
          comp_cols.push_back(j);
        }
      const size_t nr = comp_rows.size(), nc = comp_cols.size();
      sub.assign(nr, std::vector<double>(nc, gate_cost));
      sub_edge.assign(nr, std::vector<int>(nc, -1));
      for (size_t k = 0; k < allowed.size(); ++k) {
        const GatedEdge& e = allowed[k];
        if (sets.Find(e.row) != c) continue;
        sub[pos[e.row]][pos[rows + e.col]] = e.cost;
        sub_edge[pos[e.row]][pos[rows + e.col]] = static_cast<int>(k);
      }
      for (const Assignment& m : MunkresAssignment(sub)) {
        if (sub_edge[m.row][m.col] >= 0) out.push_back(sub_edge[m.row][m.col]);
      }
    }
  }
  std::sort(out.begin(), out.end(), [&](int a, int b) { return allowed[a].row < allowed[b].row; });
}

}  // namespace

std::vector<int> GatedMunkresAssignment(int rows, int cols, const std::vector<GatedEdge>& allowed,
                                        double gate_cost) {
  Buffers ws;
  std::vector<int> out;
  SolveGated(rows, cols, allowed, gate_cost, &ws, &out);
  return out;
}

void GatedMunkresAssignment(int rows, int cols, const std::vector<GatedEdge>& allowed,
                            double gate_cost, GatedMunkresWorkspace* ws, std::vector<int>* chosen) {
  SolveGated(rows, cols, allowed, gate_cost, WorkspaceAccess::Of(ws), chosen);
}

}  // namespace cdkf
