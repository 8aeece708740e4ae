#include "cdkf/fusion/graph_laplacian.h"

#include <cmath>
#include <cstddef>

#include <Eigen/Cholesky>

#include "cdkf/check.h"

namespace cdkf {

namespace {

// One row per node, one column per axis: the three axes are solved as three right-hand sides.
using NodeMat = Eigen::Matrix<double, Eigen::Dynamic, 3>;

// L = D - A of the fully connected graph over `v0` (header comment for the weights).
Eigen::MatrixXd BuildLaplacian(const NodeMat& v0, const std::vector<int>& agent,
                               const LaplacianParams& params) {
  const Eigen::Index n = v0.rows();
  const bool gaussian = params.edge_scale > 0.0;
  const double inv_two_s2 = gaussian ? 1.0 / (2.0 * params.edge_scale * params.edge_scale) : 0.0;
  Eigen::MatrixXd laplacian = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i + 1; j < n; ++j) {
      double w = gaussian ? std::exp(-(v0.row(i) - v0.row(j)).squaredNorm() * inv_two_s2) : 1.0;
      if (agent[static_cast<std::size_t>(i)] != agent[static_cast<std::size_t>(j)]) {
        w *= params.cross_agent_factor;
      }
      laplacian(i, j) = -w;
      laplacian(j, i) = -w;
      laplacian(i, i) += w;
      laplacian(j, j) += w;
    }
  }
  return laplacian;
}

}  // namespace

std::vector<Eigen::Vector3d> LaplacianRefine(const std::vector<Eigen::Vector3d>& points,
                                             const std::vector<int>& agent,
                                             const std::vector<LaplacianAnchor>& anchors,
                                             const LaplacianParams& params) {
  CDKF_CHECK(agent.size() == points.size());
  if (points.empty()) return points;
  const Eigen::Index n = static_cast<Eigen::Index>(points.size());

  NodeMat v0(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) v0.row(i) = points[static_cast<std::size_t>(i)].transpose();

  const Eigen::MatrixXd laplacian = BuildLaplacian(v0, agent, params);

  // The header's normal equations N v = L^T delta + anchor_weight^2 S c + regularization^2 v0
  // with N = L^T L + anchor_weight^2 S + regularization^2 I and delta = L v0, solved for the
  // displacement u = v - v0: subtracting N v0 cancels L^T delta - L^T L v0 and the weak-anchor
  // term exactly, leaving N u = anchor_weight^2 S (c - v0). Same matrix, same minimiser, but the
  // rounding now scales with the anchor shifts instead of the absolute coordinates; the literal
  // form loses ~1e-6 m at 30 unit-weight nodes 15 m from the origin, because the common
  // translation is held only by regularization^2 (1e-6) and the system's condition is ~1e9.
  const double reg2 = params.regularization * params.regularization;
  const double anchor2 = params.anchor_weight * params.anchor_weight;
  Eigen::MatrixXd normal = laplacian.transpose() * laplacian;
  normal.diagonal().array() += reg2;
  NodeMat rhs = NodeMat::Zero(n, 3);

  std::vector<char> anchored(points.size(), 0);
  for (const LaplacianAnchor& anchor : anchors) {
    CDKF_CHECK(anchor.node >= 0 && anchor.node < n);
    CDKF_CHECK(!anchored[static_cast<std::size_t>(anchor.node)]);
    anchored[static_cast<std::size_t>(anchor.node)] = 1;
    normal(anchor.node, anchor.node) += anchor2;
    rhs.row(anchor.node) = anchor2 * (anchor.target.transpose() - v0.row(anchor.node));
  }

  // One factorisation, three right-hand sides (x, y, z).
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
  if (ldlt.info() != Eigen::Success) return points;
  const NodeMat v = v0 + ldlt.solve(rhs);
  if (!v.allFinite()) return points;

  std::vector<Eigen::Vector3d> refined(points.size());
  for (Eigen::Index i = 0; i < n; ++i) refined[static_cast<std::size_t>(i)] = v.row(i).transpose();
  return refined;
}

}  // namespace cdkf
