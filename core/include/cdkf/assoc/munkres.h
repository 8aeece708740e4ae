// MunkresAssignment: a port of the munkres.py (Brian Clapper's Munkres / Kuhn-Munkres) that the
// KITTI tracking devkit and AB3DMOT's evaluate.py bundle, step for step, so that equal-cost
// alternatives resolve the way the published evaluator resolves them.
//
// Pure function; safe to call from any thread.
#pragma once

#include <memory>
#include <vector>

#include "cdkf/assoc/hungarian.h"

namespace cdkf {

// `cost` is rows x cols (row-major vector of rows; all rows of equal length). The matrix is padded
// with zeros to a square, solved, and the starred pairs inside the original matrix are returned in
// row-major order (so min(rows, cols) pairs when the matrix is not empty).
// REQUIRES: every entry is finite.
std::vector<Assignment> MunkresAssignment(const std::vector<std::vector<double>>& cost);

// An allowed pair of a gated assignment problem.
struct GatedEdge {
  int row = 0;
  int col = 0;
  double cost = 0;
};

// Minimum-cost assignment of a rows x cols problem whose only allowed pairs are `allowed`; every
// other pair costs `gate_cost` (the evaluator's 1e9, which dominates any sum of allowed costs).
// Returns the indices into `allowed` of the chosen allowed pairs, sorted by row.
//
// The problem is split into the connected components of its allowed pairs and each component is
// solved with MunkresAssignment (gated entries set to gate_cost). Any optimal assignment of the
// whole matrix uses as many allowed pairs as possible at least cost, and allowed pairs never
// cross components, so this chooses the same allowed pairs as MunkresAssignment on the whole
// dense matrix whenever that optimum is unique, in a fraction of the time (a frame's boxes are
// mostly far from each other).
// REQUIRES: each (row, col) appears at most once in `allowed`, with row < rows and col < cols.
std::vector<int> GatedMunkresAssignment(int rows, int cols, const std::vector<GatedEdge>& allowed,
                                        double gate_cost);

// Buffers of GatedMunkresAssignment reused across calls (the evaluator solves one small problem
// per frame and pass: allocating them each time cost more than most solves). Holds nothing that
// carries over from one call to the next. Opaque (the buffers are defined in munkres.cpp) and
// move-only; a moved-from workspace can be used again. Thread-compatible: one call at a time per
// workspace.
class GatedMunkresWorkspace {
 public:
  GatedMunkresWorkspace();
  ~GatedMunkresWorkspace();
  GatedMunkresWorkspace(GatedMunkresWorkspace&&) noexcept;
  GatedMunkresWorkspace& operator=(GatedMunkresWorkspace&&) noexcept;

  struct Buffers;  // defined only in the .cpp: the buffers stay out of this header

 private:
  friend struct WorkspaceAccess;
  std::unique_ptr<Buffers> buffers_;
};

// The same into *chosen (cleared first), with the buffers of *ws.
void GatedMunkresAssignment(int rows, int cols, const std::vector<GatedEdge>& allowed,
                            double gate_cost, GatedMunkresWorkspace* ws, std::vector<int>* chosen);

}  // namespace cdkf
