// Tests of the two assignment solvers: LinearSumAssignment (SciPy's rectangular LSAP) and
// MunkresAssignment (the evaluator's munkres.py), against a brute-force optimum on all small
// shapes, on tie-heavy integer matrices, on gated matrices, and against each other.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/assoc/munkres.h"

namespace cdkf {
namespace {

using Rows = std::vector<std::vector<double>>;

Rows ToRows(const Eigen::MatrixXd& m) {
  Rows rows(m.rows(), std::vector<double>(m.cols()));
  for (int i = 0; i < m.rows(); ++i)
    for (int j = 0; j < m.cols(); ++j) rows[i][j] = m(i, j);
  return rows;
}

std::string MatrixToString(const Eigen::MatrixXd& m) {
  std::string out =
      "cost (" + std::to_string(m.rows()) + " x " + std::to_string(m.cols()) + ") =\n";
  char buf[32];
  for (int i = 0; i < m.rows(); ++i) {
    out += "  [";
    for (int j = 0; j < m.cols(); ++j) {
      std::snprintf(buf, sizeof(buf), j ? ", %.17g" : "%.17g", m(i, j));
      out += buf;
    }
    out += "]\n";
  }
  return out;
}

std::string AssignmentToString(const std::vector<Assignment>& a) {
  std::string out = "{";
  for (size_t k = 0; k < a.size(); ++k) {
    out += (k ? ", (" : "(") + std::to_string(a[k].row) + ", " + std::to_string(a[k].col) + ")";
  }
  return out + "}";
}

double TotalCost(const Eigen::MatrixXd& cost, const std::vector<Assignment>& a) {
  double total = 0.0;
  for (const Assignment& p : a) total += cost(p.row, p.col);
  return total;
}

// Minimum total cost over all injective assignments of min(rows, cols) pairs, by enumeration.
double BruteForceOptimum(const Eigen::MatrixXd& cost) {
  const bool wide = cost.rows() <= cost.cols();
  const Eigen::MatrixXd c = wide ? cost : Eigen::MatrixXd(cost.transpose());
  const int n = static_cast<int>(c.rows());
  const int m = static_cast<int>(c.cols());
  std::vector<char> used(m, 0);
  double best = std::numeric_limits<double>::infinity();
  std::function<void(int, double)> recurse = [&](int row, double sum) {
    if (row == n) {
      best = std::min(best, sum);
      return;
    }
    for (int j = 0; j < m; ++j) {
      if (used[j]) continue;
      used[j] = 1;
      recurse(row + 1, sum + c(row, j));
      used[j] = 0;
    }
  };
  recurse(0, 0.0);
  return best;
}

// Checks that `a` is a valid assignment of `cost`: min(rows, cols) pairs, indices in range, each
// row and each column at most once, and (if `sorted_by_row`) rows strictly increasing.
void ExpectValidAssignment(const Eigen::MatrixXd& cost, const std::vector<Assignment>& a,
                           bool sorted_by_row, const std::string& solver) {
  const int n = static_cast<int>(cost.rows());
  const int m = static_cast<int>(cost.cols());
  ASSERT_EQ(static_cast<int>(a.size()), std::min(n, m))
      << solver << " " << AssignmentToString(a) << "\n"
      << MatrixToString(cost);
  std::vector<char> row_used(n, 0), col_used(m, 0);
  for (size_t k = 0; k < a.size(); ++k) {
    const Assignment& p = a[k];
    ASSERT_GE(p.row, 0) << solver;
    ASSERT_LT(p.row, n) << solver;
    ASSERT_GE(p.col, 0) << solver;
    ASSERT_LT(p.col, m) << solver;
    EXPECT_FALSE(row_used[p.row]) << solver << " row " << p.row << " used twice in "
                                  << AssignmentToString(a) << "\n"
                                  << MatrixToString(cost);
    EXPECT_FALSE(col_used[p.col]) << solver << " column " << p.col << " used twice in "
                                  << AssignmentToString(a) << "\n"
                                  << MatrixToString(cost);
    row_used[p.row] = 1;
    col_used[p.col] = 1;
    if (sorted_by_row && k > 0) {
      EXPECT_LT(a[k - 1].row, p.row) << solver << " not sorted by row: " << AssignmentToString(a);
    }
  }
}

// Runs both solvers on `cost` and checks validity and optimality against brute force.
void ExpectBothOptimal(const Eigen::MatrixXd& cost, double tolerance) {
  const double optimum = BruteForceOptimum(cost);
  const std::vector<Assignment> lsa = LinearSumAssignment(cost);
  ExpectValidAssignment(cost, lsa, /*sorted_by_row=*/true, "LinearSumAssignment");
  EXPECT_NEAR(TotalCost(cost, lsa), optimum, tolerance)
      << "LinearSumAssignment " << AssignmentToString(lsa) << "\n"
      << MatrixToString(cost);
  const std::vector<Assignment> munkres = MunkresAssignment(ToRows(cost));
  // munkres.h returns the pairs in row-major order, so also sorted by row.
  ExpectValidAssignment(cost, munkres, /*sorted_by_row=*/true, "MunkresAssignment");
  EXPECT_NEAR(TotalCost(cost, munkres), optimum, tolerance)
      << "MunkresAssignment " << AssignmentToString(munkres) << "\n"
      << MatrixToString(cost);
}

// ---------------------------------------------------------------------------------------------
// Brute force on all small shapes.

TEST(AssignmentSolversTest, OptimalOnAllSmallShapesWithRealCosts) {
  std::mt19937 rng(20240612);
  std::uniform_real_distribution<double> value(-5.0, 10.0);
  for (int n = 1; n <= 7; ++n) {
    for (int m = 1; m <= 7; ++m) {
      for (int trial = 0; trial < 30; ++trial) {
        Eigen::MatrixXd cost(n, m);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < m; ++j) cost(i, j) = value(rng);
        SCOPED_TRACE("shape " + std::to_string(n) + " x " + std::to_string(m) + ", trial " +
                     std::to_string(trial));
        ExpectBothOptimal(cost, 1e-9);
      }
    }
  }
}

TEST(AssignmentSolversTest, OptimalOnTieHeavyIntegerCosts) {
  std::mt19937 rng(77);
  std::uniform_int_distribution<int> value(0, 2);
  for (int n = 1; n <= 7; ++n) {
    for (int m = 1; m <= 7; ++m) {
      for (int trial = 0; trial < 30; ++trial) {
        Eigen::MatrixXd cost(n, m);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < m; ++j) cost(i, j) = value(rng);
        SCOPED_TRACE("shape " + std::to_string(n) + " x " + std::to_string(m) + ", trial " +
                     std::to_string(trial));
        ExpectBothOptimal(cost, 1e-9);
      }
    }
  }
}

TEST(AssignmentSolversTest, OptimalOnCostsOfTrackerScale) {
  // Costs like 1 - IoU or negated IoU, in [-1, 1], with many exact zeros.
  std::mt19937 rng(5150);
  std::uniform_real_distribution<double> value(-1.0, 1.0);
  std::bernoulli_distribution zero(0.4);
  for (int n = 1; n <= 6; ++n) {
    for (int m = 1; m <= 6; ++m) {
      for (int trial = 0; trial < 20; ++trial) {
        Eigen::MatrixXd cost(n, m);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < m; ++j) cost(i, j) = zero(rng) ? 0.0 : value(rng);
        SCOPED_TRACE("shape " + std::to_string(n) + " x " + std::to_string(m));
        ExpectBothOptimal(cost, 1e-9);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Empty input.

TEST(LinearSumAssignmentTest, EmptyMatrixGivesEmptyAssignment) {
  EXPECT_TRUE(LinearSumAssignment(Eigen::MatrixXd(0, 0)).empty());
  EXPECT_TRUE(LinearSumAssignment(Eigen::MatrixXd(0, 5)).empty());
  EXPECT_TRUE(LinearSumAssignment(Eigen::MatrixXd(5, 0)).empty());
}

TEST(MunkresAssignmentTest, EmptyMatrixGivesEmptyAssignment) {
  EXPECT_TRUE(MunkresAssignment({}).empty());
  EXPECT_TRUE(MunkresAssignment(Rows(1)).empty());
  EXPECT_TRUE(MunkresAssignment(Rows(4)).empty());  // 4 x 0: four empty rows
}

// ---------------------------------------------------------------------------------------------
// Tie-breaking.

TEST(LinearSumAssignmentTest, ConstantMatrixGivesIdentity) {
  // SciPy >= 1.4.1 (scipy/scipy#11602): a constant square matrix yields the identity.
  const std::vector<Assignment> expected = {{0, 0}, {1, 1}, {2, 2}};
  EXPECT_EQ(LinearSumAssignment(Eigen::MatrixXd::Ones(3, 3)), expected);
  const std::vector<Assignment> expected5 = {{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}};
  EXPECT_EQ(LinearSumAssignment(Eigen::MatrixXd::Constant(5, 5, -2.5)), expected5);
}

TEST(LinearSumAssignmentTest, ScipyDocumentationExample) {
  // The example of scipy.optimize.linear_sum_assignment's docstring: row_ind [0, 1, 2],
  // col_ind [1, 0, 2], cost 5.
  Eigen::MatrixXd cost(3, 3);
  cost << 4, 1, 3, 2, 0, 5, 3, 2, 2;
  const std::vector<Assignment> expected = {{0, 1}, {1, 0}, {2, 2}};
  EXPECT_EQ(LinearSumAssignment(cost), expected);
  EXPECT_EQ(MunkresAssignment(ToRows(cost)), expected);
}

TEST(LinearSumAssignmentTest, TallMatrixReportsOriginalRowsSorted) {
  // 4 x 2: the solver transposes internally; the result must be in the original orientation.
  Eigen::MatrixXd cost(4, 2);
  cost << 9, 9, 1, 9, 9, 9, 9, 1;
  const std::vector<Assignment> expected = {{1, 0}, {3, 1}};
  EXPECT_EQ(LinearSumAssignment(cost), expected);
  EXPECT_EQ(MunkresAssignment(ToRows(cost)), expected);
  // Crossed: the original row order is not the column order.
  cost << 9, 9, 9, 1, 9, 9, 1, 9;
  const std::vector<Assignment> crossed = {{1, 1}, {3, 0}};
  EXPECT_EQ(LinearSumAssignment(cost), crossed);
  EXPECT_EQ(MunkresAssignment(ToRows(cost)), crossed);
}

TEST(MunkresAssignmentTest, ConstantMatrixGivesIdentity) {
  // munkres.py's step 2 stars zeros in row-major order, so an all-zero reduced matrix stars the
  // diagonal.
  const std::vector<Assignment> expected = {{0, 0}, {1, 1}, {2, 2}};
  EXPECT_EQ(MunkresAssignment(Rows(3, std::vector<double>(3, 1.0))), expected);
}

// ---------------------------------------------------------------------------------------------
// Gated matrices (the evaluator's use of Munkres: 1e9 marks a forbidden pair).

constexpr double kGate = 1e9;

TEST(MunkresAssignmentTest, AvoidsGatedPairsWhenPossible) {
  // Only the anti-diagonal is allowed, even though gating makes the cheap diagonal-free choice
  // non-obvious to a greedy pass.
  const Rows cost = {{kGate, kGate, 0.9}, {kGate, 0.8, 0.1}, {0.7, 0.05, 0.0}};
  const std::vector<Assignment> a = MunkresAssignment(cost);
  const std::vector<Assignment> expected = {{0, 2}, {1, 1}, {2, 0}};
  EXPECT_EQ(a, expected) << AssignmentToString(a);
}

// Lexicographic brute force for gated matrices: fewest gated pairs first, then least cost of the
// ungated pairs. Exact, unlike summing 1e9 with small costs.
struct GatedOptimum {
  int gated = 0;
  double cost = 0.0;
};

GatedOptimum BruteForceGated(const Eigen::MatrixXd& cost) {
  const bool wide = cost.rows() <= cost.cols();
  const Eigen::MatrixXd c = wide ? cost : Eigen::MatrixXd(cost.transpose());
  const int n = static_cast<int>(c.rows());
  const int m = static_cast<int>(c.cols());
  std::vector<char> used(m, 0);
  GatedOptimum best{std::numeric_limits<int>::max(), 0.0};
  std::function<void(int, int, double)> recurse = [&](int row, int gated, double sum) {
    if (row == n) {
      if (gated < best.gated || (gated == best.gated && sum < best.cost)) best = {gated, sum};
      return;
    }
    for (int j = 0; j < m; ++j) {
      if (used[j]) continue;
      used[j] = 1;
      const bool is_gated = c(row, j) >= kGate;
      recurse(row + 1, gated + (is_gated ? 1 : 0), sum + (is_gated ? 0.0 : c(row, j)));
      used[j] = 0;
    }
  };
  recurse(0, 0, 0.0);
  return best;
}

TEST(AssignmentSolversTest, GatedRandomMatricesAvoidGatesWhenPossible) {
  std::mt19937 rng(4711);
  std::uniform_real_distribution<double> value(0.0, 1.0);
  std::bernoulli_distribution gate(0.5);
  int with_gate_free_solution = 0;
  for (int n = 1; n <= 6; ++n) {
    for (int m = 1; m <= 6; ++m) {
      for (int trial = 0; trial < 30; ++trial) {
        Eigen::MatrixXd cost(n, m);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < m; ++j) cost(i, j) = gate(rng) ? kGate : value(rng);
        const GatedOptimum best = BruteForceGated(cost);
        if (best.gated == 0) ++with_gate_free_solution;
        const std::vector<Assignment> solutions[] = {MunkresAssignment(ToRows(cost)),
                                                     LinearSumAssignment(cost)};
        const char* names[] = {"MunkresAssignment", "LinearSumAssignment"};
        for (int s = 0; s < 2; ++s) {
          const std::vector<Assignment>& a = solutions[s];
          ExpectValidAssignment(cost, a, /*sorted_by_row=*/true, names[s]);
          int gated = 0;
          double ungated_cost = 0.0;
          for (const Assignment& p : a) {
            if (cost(p.row, p.col) >= kGate) {
              ++gated;
            } else {
              ungated_cost += cost(p.row, p.col);
            }
          }
          EXPECT_EQ(gated, best.gated) << names[s] << " " << AssignmentToString(a) << "\n"
                                       << MatrixToString(cost);
          // Small costs added to and subtracted from 1e9 during the solve lose ~1e-7.
          EXPECT_NEAR(ungated_cost, best.cost, 1e-6)
              << names[s] << " " << AssignmentToString(a) << "\n"
              << MatrixToString(cost);
        }
      }
    }
  }
  EXPECT_GT(with_gate_free_solution, 100);  // the interesting case occurs often enough
}

// ---------------------------------------------------------------------------------------------
// The solvers against each other on larger matrices.

TEST(AssignmentSolversTest, AgreeOnTotalCostUpTo30x40) {
  std::mt19937 rng(99991);
  std::uniform_int_distribution<int> rows(1, 30);
  std::uniform_int_distribution<int> cols(1, 40);
  std::uniform_real_distribution<double> value(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    // Include the largest shapes and both orientations explicitly.
    int n = rows(rng);
    int m = cols(rng);
    if (trial == 0) n = 30, m = 40;
    if (trial == 1) n = 40, m = 30;
    if (trial == 2) n = 30, m = 30;
    Eigen::MatrixXd cost(n, m);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) cost(i, j) = value(rng);
    const std::vector<Assignment> lsa = LinearSumAssignment(cost);
    const std::vector<Assignment> munkres = MunkresAssignment(ToRows(cost));
    ExpectValidAssignment(cost, lsa, /*sorted_by_row=*/true, "LinearSumAssignment");
    ExpectValidAssignment(cost, munkres, /*sorted_by_row=*/true, "MunkresAssignment");
    EXPECT_NEAR(TotalCost(cost, lsa), TotalCost(cost, munkres), 1e-9)
        << "shape " << n << " x " << m << ", trial " << trial;
  }
}

TEST(AssignmentSolversTest, AgreeOnTieHeavyLargerMatrices) {
  std::mt19937 rng(31337);
  std::uniform_int_distribution<int> rows(1, 30);
  std::uniform_int_distribution<int> cols(1, 40);
  std::uniform_int_distribution<int> value(0, 3);
  for (int trial = 0; trial < 100; ++trial) {
    const int n = rows(rng);
    const int m = cols(rng);
    Eigen::MatrixXd cost(n, m);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) cost(i, j) = value(rng);
    const std::vector<Assignment> lsa = LinearSumAssignment(cost);
    const std::vector<Assignment> munkres = MunkresAssignment(ToRows(cost));
    ExpectValidAssignment(cost, lsa, /*sorted_by_row=*/true, "LinearSumAssignment");
    ExpectValidAssignment(cost, munkres, /*sorted_by_row=*/true, "MunkresAssignment");
    EXPECT_EQ(TotalCost(cost, lsa), TotalCost(cost, munkres))
        << "shape " << n << " x " << m << ", trial " << trial << "\n"
        << MatrixToString(cost);
  }
}

// The evaluator's decomposed solver must pick the same allowed pairs as munkres.py on the whole
// gated matrix (1e9 for forbidden pairs), on sparse random frames like the evaluator's.
TEST(GatedMunkresAssignmentTest, SameAllowedPairsAsDenseMunkres) {
  constexpr double kGate = 1e9;
  std::mt19937 rng(99);
  std::uniform_real_distribution<double> cost(0.0, 0.75), u(0.0, 1.0);
  GatedMunkresWorkspace ws;
  std::vector<int> chosen;
  for (int trial = 0; trial < 400; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 14), cols = 1 + static_cast<int>(rng() % 14);
    const double density = 0.05 + 0.4 * u(rng);
    std::vector<std::vector<double>> dense(rows, std::vector<double>(cols, kGate));
    std::vector<GatedEdge> allowed;
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j)
        if (u(rng) < density) {
          dense[i][j] = cost(rng);
          allowed.push_back({i, j, dense[i][j]});
        }
    std::vector<std::pair<int, int>> expected;
    for (const Assignment& a : MunkresAssignment(dense))
      if (dense[a.row][a.col] < kGate) expected.push_back({a.row, a.col});
    std::vector<std::pair<int, int>> got;
    for (int k : GatedMunkresAssignment(rows, cols, allowed, kGate))
      got.push_back({allowed[k].row, allowed[k].col});
    ASSERT_EQ(got, expected) << "trial " << trial << ", " << rows << "x" << cols << " matrix";
    // One workspace and output vector for all trials, as the evaluator reuses them per frame.
    GatedMunkresAssignment(rows, cols, allowed, kGate, &ws, &chosen);
    ASSERT_EQ(chosen, GatedMunkresAssignment(rows, cols, allowed, kGate)) << "trial " << trial;
  }
  GatedMunkresAssignment(4, 4, {}, kGate, &ws, &chosen);
  EXPECT_TRUE(chosen.empty()) << "the output is cleared";
}

TEST(GatedMunkresAssignmentTest, EmptyAndFullyGated) {
  EXPECT_TRUE(GatedMunkresAssignment(0, 5, {}, 1e9).empty());
  EXPECT_TRUE(GatedMunkresAssignment(3, 3, {}, 1e9).empty());
  const std::vector<GatedEdge> one = {{2, 1, 0.3}};
  EXPECT_EQ(GatedMunkresAssignment(3, 3, one, 1e9), std::vector<int>{0});
}

}  // namespace
}  // namespace cdkf
