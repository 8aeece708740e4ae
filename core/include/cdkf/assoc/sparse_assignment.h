// Assignment over a sparse set of allowed pairs, solved per connected component, and the spatial
// gate that produces the allowed pairs of a CIoU association.
//
// Dense association (every detection against every track, one Hungarian over the whole matrix)
// costs O(n^2) affinities and O(n^3) assignment. Here only pairs that can pass the affinity
// threshold are scored (a GridIndex query with a radius derived from the threshold, so no
// passing pair is ever missed), and each connected component of the bipartite graph of allowed
// pairs gets its own small Hungarian: with a bounded density the work grows close to linearly
// with the scene.
//
// The result is a maximum-cardinality, then minimum-cost matching of the allowed pairs. It can
// differ from "dense Hungarian, then drop pairs below the threshold" (AB3DMOT's rule), where a
// pair that can never be kept still steers the solution; the ab3dmot preset keeps the dense rule
// to stay byte-identical with the original.
#pragma once

#include <limits>
#include <memory>
#include <vector>

#include "cdkf/assoc/hungarian.h"
#include "cdkf/geometry/box.h"
#include "cdkf/geometry/iou.h"

namespace cdkf {

struct CandidatePair {
  int row = 0;
  int col = 0;
  double cost = 0;  // finite
};

// Per connected component of the candidate graph, LinearSumAssignment on the component's dense
// matrix (so its tie-breaking carries over), keeping only candidate pairs. Non-candidate entries
// cost `missing_cost`: by default (NaN) more than any sum of candidate costs, which gives as many
// pairs as possible, then the least total cost; a finite value (above every candidate cost) makes
// it the dense problem in which every non-candidate pair costs that much, e.g. 1 for a CIoU
// association (-CIoU of two far-apart boxes tends to 1). Sorted by row.
// REQUIRES: every pair's row in [0, rows), col in [0, cols), each (row, col) at most once.
std::vector<Assignment> SparseAssignment(
    int rows, int cols, const std::vector<CandidatePair>& pairs,
    double missing_cost = std::numeric_limits<double>::quiet_NaN());

// Scratch buffers of SparseAssignment (its components' Hungarian buffers included), kept by a
// caller that solves one problem per frame and reused across calls. Holds nothing that carries
// over from one call to the next. Opaque (the buffers are defined in sparse_assignment.cpp) and
// move-only; a moved-from workspace can be used again. Thread-compatible: one call at a time per
// workspace.
class SparseAssignmentWorkspace {
 public:
  SparseAssignmentWorkspace();
  ~SparseAssignmentWorkspace();
  SparseAssignmentWorkspace(SparseAssignmentWorkspace&&) noexcept;
  SparseAssignmentWorkspace& operator=(SparseAssignmentWorkspace&&) noexcept;

  struct Buffers;  // defined only in the .cpp: the buffers stay out of this header

 private:
  friend struct WorkspaceAccess;
  std::unique_ptr<Buffers> buffers_;
};

// The same, writing the assignments to *out (cleared first) and using *ws for scratch.
void SparseAssignment(int rows, int cols, const std::vector<CandidatePair>& pairs,
                      double missing_cost, SparseAssignmentWorkspace* ws,
                      std::vector<Assignment>* out);

// Every (row, col) with Ciou3d(rows[row], cols[col]) >= min_ciou, with cost = -CIoU, found through
// a GridIndex over the columns' centres. The gate radius comes from ciou.h's definition: a pair
// whose footprints' circumscribed circles are apart has IoU = 0, and then CIoU <= -rho^2 / c^2
// with c <= rho + sqrt(3) (h_a + h_b) (h: half the 3-D diagonal), so CIoU >= t < 0 needs
// rho <= sqrt(-t) / (1 - sqrt(-t)) * sqrt(3) (h_a + h_b). A threshold <= -1 cannot gate (every
// pair is a candidate). `float_affinity` rounds each CIoU to float first (as AB3DMOT's tracker
// stores affinities), for the comparison and the cost.
std::vector<CandidatePair> CiouCandidates(const std::vector<Box3D>& rows,
                                          const std::vector<Box3D>& cols, double min_ciou,
                                          bool float_affinity);
// The same on prepared boxes, writing the pairs to *out (cleared first).
void CiouCandidates(const std::vector<PreparedBox>& rows, const std::vector<PreparedBox>& cols,
                    double min_ciou, bool float_affinity, std::vector<CandidatePair>* out);

}  // namespace cdkf
