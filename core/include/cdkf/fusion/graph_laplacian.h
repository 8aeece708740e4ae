// Graph-Laplacian refinement of a frame's detection centroids (paper Section II-B, after
// Sorkine's Laplacian mesh editing and the TSA graph fusion).
//
// The nodes are all of the frame's detection centroids v0 (all agents). The graph is fully
// connected with weights w_ij = exp(-|v0_i - v0_j|^2 / (2 s^2)) (s = edge_scale; s <= 0 gives
// unit weights), multiplied by cross_agent_factor when i and j come from different agents.
// L = D - A. The differential coordinates delta = L v0 encode the local shape. Anchors fix chosen
// nodes at target positions c_a (for example the fused position of a cross-agent match) with
// weight anchor_weight; every node also carries a data row at its own position with weight
// regularization (the paper's identity extension [L; I]), which makes the system non-singular,
// leaves the positions unchanged when there are no other anchors, and keeps the squared
// Laplacian from extrapolating anchor shifts across the frame (with a tiny regularization,
// boxes far from any anchor moved metres on V2V4Real). The refined positions solve, for the three
// axes at once,
//
//   argmin_v  |L v - delta|^2 + sum_a anchor_weight^2 |v_a - c_a|^2
//                             + regularization^2 |v - v0|^2
//
// through the normal equations (L^T L + anchor_weight^2 S + regularization^2 I) v = L^T delta +
// anchor_weight^2 S c + regularization^2 v0 (S selects anchored nodes), solved with Eigen's LDLT,
// never an explicit inverse. Pure function; thread-safe.
//
// Sparsification (min_edge_weight > 0 with edge_scale > 0): an edge whose weight (cross-agent
// factor included) is below min_edge_weight is dropped; the others are found through a GridIndex,
// within s * sqrt(2 ln(max(1, cross_agent_factor) / min_edge_weight)). The system then splits
// into the connected components of the kept graph (L^T L only couples nodes two edges apart):
// a component without anchors keeps its positions exactly, the others are solved on their own
// (dense Cholesky up to kDenseComponent nodes, else Jacobi-preconditioned conjugate gradients
// to a relative residual of 1e-12, applying L twice instead of forming L^T L), so the cost
// follows the scene's
// local density instead of n^3. With 1e-6 the dropped edges are over 52 m apart at s = 10 m.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace cdkf {

struct LaplacianParams {
  double edge_scale = 10.0;         // [m] Gaussian edge-weight scale s; <= 0: unit weights
  double cross_agent_factor = 1.0;  // multiplier of edges between different agents
  double anchor_weight = 10.0;      // weight of an anchor row
  double regularization = 1.0;      // weight of every node's data row at its own position
  double min_edge_weight = 0.0;     // edges lighter than this are dropped; 0 = fully connected
};

// Components up to this many nodes are solved densely when sparsifying.
inline constexpr int kDenseComponent = 400;

struct LaplacianAnchor {
  int node = 0;            // index into the points
  Eigen::Vector3d target;  // anchored position c_a
};

// `points[i]` is node i's centroid, `agent[i]` the agent that detected it (same size).
// REQUIRES: every anchor's node is in range; an anchored node may appear once.
std::vector<Eigen::Vector3d> LaplacianRefine(const std::vector<Eigen::Vector3d>& points,
                                             const std::vector<int>& agent,
                                             const std::vector<LaplacianAnchor>& anchors,
                                             const LaplacianParams& params);

// Scratch buffers of LaplacianRefine, kept by a caller that refines one frame after another and
// reused across calls (no state between calls). Opaque (the buffers are defined in
// graph_laplacian.cpp) and move-only; a moved-from workspace can be used again.
// Thread-compatible: one call at a time per workspace.
class LaplacianWorkspace {
 public:
  LaplacianWorkspace();
  ~LaplacianWorkspace();
  LaplacianWorkspace(LaplacianWorkspace&&) noexcept;
  LaplacianWorkspace& operator=(LaplacianWorkspace&&) noexcept;

  struct Buffers;  // defined only in the .cpp: the buffers stay out of this header

 private:
  friend struct WorkspaceAccess;
  std::unique_ptr<Buffers> buffers_;
};

// The same, writing the refined positions to *refined and using *ws for scratch.
void LaplacianRefine(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& agent,
                     const std::vector<LaplacianAnchor>& anchors, const LaplacianParams& params,
                     LaplacianWorkspace* ws, std::vector<Eigen::Vector3d>* refined);

}  // namespace cdkf
