// Optimal assignment (linear sum assignment) solvers.
//
// Two solvers live here on purpose, because published numbers depend on their tie-breaking:
//  * LinearSumAssignment: a port of SciPy's `linear_sum_assignment` (Crouse's shortest augmenting
//    path, scipy/optimize/rectangular_lsap), which AB3DMOT's tracker calls. Same visiting order,
//    so equal-cost alternatives resolve the same way.
//  * MunkresAssignment (munkres.h): a port of the munkres.py bundled with the KITTI/AB3DMOT
//    evaluator.
// Both are pure functions of their input; safe to call from any thread.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace cdkf {

struct Assignment {
  int row = 0;
  int col = 0;
  friend bool operator==(const Assignment&, const Assignment&) = default;
};

// Minimum-cost assignment of rows to columns of a rectangular cost matrix: min(rows, cols) pairs,
// sorted by row. Empty when either dimension is 0.
// REQUIRES: every entry is finite.
std::vector<Assignment> LinearSumAssignment(const Eigen::MatrixXd& cost);

// Scratch buffers of LinearSumAssignment, kept by a caller that solves many small problems and
// reused across calls, so that a solve allocates nothing once they have grown to the largest
// problem. Holds nothing that carries over from one call to the next. Opaque (the buffers are
// defined in hungarian.cpp) and move-only; a moved-from workspace can be used again.
// Thread-compatible: one call at a time per workspace.
class HungarianWorkspace {
 public:
  HungarianWorkspace();
  ~HungarianWorkspace();
  HungarianWorkspace(HungarianWorkspace&&) noexcept;
  HungarianWorkspace& operator=(HungarianWorkspace&&) noexcept;

  struct Buffers;  // defined only in the .cpp: the buffers stay out of this header

 private:
  friend struct WorkspaceAccess;
  std::unique_ptr<Buffers> buffers_;
};

// The same, writing the pairs to *out (cleared first) and using *ws for scratch.
void LinearSumAssignment(const Eigen::Ref<const Eigen::MatrixXd>& cost, HungarianWorkspace* ws,
                         std::vector<Assignment>* out);

}  // namespace cdkf
