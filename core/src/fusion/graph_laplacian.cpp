#include "cdkf/fusion/graph_laplacian.h"

#include <Eigen/Cholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "cdkf/assoc/disjoint_sets.h"
#include "cdkf/check.h"
#include "cdkf/geometry/grid_index.h"
#include "workspace_access.h"

namespace cdkf {

struct LaplacianWorkspace::Buffers {
  Eigen::MatrixXd laplacian, normal;  // normal holds its Cholesky factor after a solve
  Eigen::Matrix<double, Eigen::Dynamic, 3> v0, rhs;
  std::vector<int> parent;
  std::vector<char> anchored;
};

LaplacianWorkspace::LaplacianWorkspace() = default;
LaplacianWorkspace::~LaplacianWorkspace() = default;
LaplacianWorkspace::LaplacianWorkspace(LaplacianWorkspace&&) noexcept = default;
LaplacianWorkspace& LaplacianWorkspace::operator=(LaplacianWorkspace&&) noexcept = default;

namespace {

using Buffers = WorkspaceAccess::Buffers<LaplacianWorkspace>;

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

// Below this many nodes the sparsified graph's edges are found by testing all pairs.
constexpr int kBruteForceNodes = 256;

// Solves the header's system for the nodes `points` with the given Laplacian into *refined.
void SolveDense(const std::vector<Eigen::Vector3d>& points, const Eigen::MatrixXd& laplacian,
                const std::vector<LaplacianAnchor>& anchors, const LaplacianParams& params,
                Buffers* ws, std::vector<Eigen::Vector3d>* refined) {
  const Eigen::Index n = static_cast<Eigen::Index>(points.size());
  NodeMat& v0 = ws->v0;
  v0.resize(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) v0.row(i) = points[static_cast<std::size_t>(i)].transpose();

  // The header's normal equations N v = L^T delta + anchor_weight^2 S c + regularization^2 v0
  // with N = L^T L + anchor_weight^2 S + regularization^2 I and delta = L v0, solved for the
  // displacement u = v - v0: subtracting N v0 cancels L^T delta - L^T L v0 and the weak-anchor
  // term exactly, leaving N u = anchor_weight^2 S (c - v0). Same matrix, same minimiser, but the
  // rounding now scales with the anchor shifts instead of the absolute coordinates; the literal
  // form loses ~1e-6 m at 30 unit-weight nodes 15 m from the origin, because the common
  // translation is held only by regularization^2 (1e-6) and the system's condition is ~1e9.
  const double reg2 = params.regularization * params.regularization;
  const double anchor2 = params.anchor_weight * params.anchor_weight;
  // L is symmetric, so L^T L = L L^T: a rank update fills the lower triangle at half the cost.
  Eigen::MatrixXd& normal = ws->normal;
  normal.setZero(n, n);
  normal.selfadjointView<Eigen::Lower>().rankUpdate(laplacian);
  normal.diagonal().array() += reg2;
  NodeMat& rhs = ws->rhs;
  rhs.setZero(n, 3);

  std::vector<char>& anchored = ws->anchored;
  anchored.assign(points.size(), 0);
  for (const LaplacianAnchor& anchor : anchors) {
    CDKF_CHECK(anchor.node >= 0 && anchor.node < n);
    CDKF_CHECK(!anchored[static_cast<std::size_t>(anchor.node)]);
    anchored[static_cast<std::size_t>(anchor.node)] = 1;
    normal(anchor.node, anchor.node) += anchor2;
    rhs.row(anchor.node) = anchor2 * (anchor.target.transpose() - v0.row(anchor.node));
  }

  // One factorisation, three right-hand sides (x, y, z). N is symmetric positive definite
  // (L^T L is semi-definite and regularization^2 > 0), so Cholesky without pivoting is stable.
  // Eigen's in-place LLT (on a Ref) factorises N where it lies, without copying it: the same L
  // as LLT<MatrixXd, Lower>.
  *refined = points;
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(normal);
  if (llt.info() != Eigen::Success) return;
  llt.solveInPlace(rhs);  // rhs: the displacement u
  rhs += v0;              // v = v0 + u
  if (!rhs.allFinite()) return;
  for (Eigen::Index i = 0; i < n; ++i)
    (*refined)[static_cast<std::size_t>(i)] = rhs.row(i).transpose();
}

std::vector<Eigen::Vector3d> SolveDense(const std::vector<Eigen::Vector3d>& points,
                                        const Eigen::MatrixXd& laplacian,
                                        const std::vector<LaplacianAnchor>& anchors,
                                        const LaplacianParams& params) {
  Buffers ws;
  std::vector<Eigen::Vector3d> refined;
  SolveDense(points, laplacian, anchors, params, &ws, &refined);
  return refined;
}

std::vector<Eigen::Vector3d> DenseRefine(const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<int>& agent,
                                         const std::vector<LaplacianAnchor>& anchors,
                                         const LaplacianParams& params) {
  if (points.empty()) return points;
  NodeMat v0(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t i = 0; i < points.size(); ++i)
    v0.row(static_cast<Eigen::Index>(i)) = points[i].transpose();
  return SolveDense(points, BuildLaplacian(v0, agent, params), anchors, params);
}

// A component of the sparsified graph, densely: its kept edges (local indices, i < j) only.
std::vector<Eigen::Vector3d> DenseComponent(
    const std::vector<Eigen::Vector3d>& points,
    const std::vector<std::vector<std::pair<int, double>>>& edges,
    const std::vector<LaplacianAnchor>& anchors, const LaplacianParams& params) {
  const Eigen::Index n = static_cast<Eigen::Index>(points.size());
  Eigen::MatrixXd laplacian = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (const auto& [j, w] : edges[static_cast<size_t>(i)]) {
      laplacian(i, j) = -w;
      laplacian(j, i) = -w;
      laplacian(i, i) += w;
      laplacian(j, j) += w;
    }
  return SolveDense(points, laplacian, anchors, params);
}

// Solves (L^T L + diag(d)) u = rhs, column by column, by conjugate gradients preconditioned with
// the matrix's diagonal (Jacobi), without forming L^T L: with k neighbours per node L^T L has
// about 4k (up to n) entries per row and its product costs n k^2, while applying L twice costs
// 2 n k per iteration (L is symmetric, so L^T L v = L (L v)). Eigen's ConjugateGradient's rule:
// zero initial guess, stop when |r| <= 1e-12 |b|, false when 2,000 iterations do not get there.
bool MatrixFreeCg(const Eigen::SparseMatrix<double>& laplacian, const Eigen::VectorXd& d,
                  const NodeMat& rhs, NodeMat* u) {
  constexpr double kTolerance = 1e-12;
  constexpr int kMaxIterations = 2000;
  const Eigen::Index n = laplacian.rows();
  Eigen::VectorXd inv_diag = d;
  for (Eigen::Index k = 0; k < laplacian.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(laplacian, k); it; ++it)
      inv_diag[it.col()] += it.value() * it.value();  // column norms^2 = row norms^2
  inv_diag = inv_diag.cwiseInverse();
  Eigen::VectorXd r(n), z(n), p(n), q(n), lp(n);
  for (int c = 0; c < 3; ++c) {
    auto x = u->col(c);
    x.setZero();
    r = rhs.col(c);
    const double rhs_norm2 = r.squaredNorm();
    if (rhs_norm2 == 0) continue;
    const double threshold =
        std::max(kTolerance * kTolerance * rhs_norm2, std::numeric_limits<double>::min());
    if (r.squaredNorm() < threshold) continue;
    p = inv_diag.cwiseProduct(r);
    double abs_new = r.dot(p);
    bool converged = false;
    for (int i = 0; i < kMaxIterations; ++i) {
      lp.noalias() = laplacian * p;
      q.noalias() = laplacian * lp;
      q += d.cwiseProduct(p);
      const double alpha = abs_new / p.dot(q);
      x += alpha * p;
      r -= alpha * q;
      if (r.squaredNorm() < threshold) {
        converged = true;
        break;
      }
      z = inv_diag.cwiseProduct(r);
      const double abs_old = abs_new;
      abs_new = r.dot(z);
      p = z + (abs_new / abs_old) * p;
    }
    if (!converged) return false;
  }
  return true;
}

// One connected component of the sparsified graph with at least one anchor, solved by conjugate
// gradients on the same normal equations (displacement form, as DenseRefine).
std::vector<Eigen::Vector3d> SparseRefine(
    const std::vector<Eigen::Vector3d>& points,
    const std::vector<std::vector<std::pair<int, double>>>& edges,  // local, i < j, weights
    const std::vector<LaplacianAnchor>& anchors, const LaplacianParams& params) {
  const int n = static_cast<int>(points.size());
  std::vector<Eigen::Triplet<double>> lt;
  std::vector<double> degree(n, 0.0);
  for (int i = 0; i < n; ++i)
    for (const auto& [j, w] : edges[i]) {
      lt.emplace_back(i, j, -w);
      lt.emplace_back(j, i, -w);
      degree[i] += w;
      degree[j] += w;
    }
  for (int i = 0; i < n; ++i) lt.emplace_back(i, i, degree[i]);
  Eigen::SparseMatrix<double> laplacian(n, n);
  laplacian.setFromTriplets(lt.begin(), lt.end());
  const double reg2 = params.regularization * params.regularization;
  const double anchor2 = params.anchor_weight * params.anchor_weight;
  Eigen::VectorXd d = Eigen::VectorXd::Constant(n, reg2);  // N - L^T L: anchors and regularisation
  NodeMat rhs = NodeMat::Zero(n, 3);
  for (const LaplacianAnchor& a : anchors) {
    d[a.node] += anchor2;
    rhs.row(a.node) = anchor2 * (a.target - points[a.node]).transpose();
  }
  NodeMat u(n, 3);
  if (!MatrixFreeCg(laplacian, d, rhs, &u)) return points;
  if (!u.allFinite()) return points;
  std::vector<Eigen::Vector3d> out(points);
  for (int i = 0; i < n; ++i) out[i] += u.row(i).transpose();
  return out;
}

void SparsifiedRefine(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& agent,
                      const std::vector<LaplacianAnchor>& anchors, const LaplacianParams& params,
                      Buffers* ws, std::vector<Eigen::Vector3d>* out) {
  const int n = static_cast<int>(points.size());
  const double s = params.edge_scale;
  const double inv_two_s2 = 1.0 / (2.0 * s * s);
  const double eps = params.min_edge_weight;
  const double radius =
      s * std::sqrt(2.0 * std::log(std::max(1.0, params.cross_agent_factor) / eps));
  // Kept edges i < j with their weights, and the components they form.
  std::vector<std::vector<std::pair<int, double>>> edges;  // filled only when not connected
  DisjointSets sets(&ws->parent, n);
  const double radius2 = radius * radius;
  auto consider = [&](int i, int j) {
    const double d2 = (points[i] - points[j]).squaredNorm();
    if (d2 > radius2) return;  // lighter than min_edge_weight: skip the exp
    double w = std::exp(-d2 * inv_two_s2);
    if (agent[i] != agent[j]) w *= params.cross_agent_factor;
    if (!(w >= eps)) return;
    edges[i].emplace_back(j, w);
    sets.Union(i, j);
  };
  if (n <= kBruteForceNodes) {  // a frame of tens of boxes: all pairs cost less than a grid
    // The kept-edge Laplacian of the whole frame, directly; when the kept graph is connected (the
    // usual frame) it is solved as it is, without splitting into components.
    Eigen::MatrixXd& laplacian = ws->laplacian;
    laplacian.setZero(n, n);
    int unions = 0;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const double d2 = (points[i] - points[j]).squaredNorm();
        if (d2 > radius2) continue;
        double w = std::exp(-d2 * inv_two_s2);
        if (agent[i] != agent[j]) w *= params.cross_agent_factor;
        if (!(w >= eps)) continue;
        laplacian(i, j) = -w;
        laplacian(j, i) = -w;
        laplacian(i, i) += w;
        laplacian(j, j) += w;
        if (sets.Union(i, j)) ++unions;
      }
    if (unions == n - 1) {
      SolveDense(points, laplacian, anchors, params, ws, out);
      return;
    }
    // Not connected: the kept edges, from the Laplacian (a kept weight w >= min_edge_weight > 0
    // is stored as -w; every other off-diagonal entry is 0).
    edges.resize(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        if (laplacian(i, j) != 0.0) edges[i].emplace_back(j, -laplacian(i, j));
  } else {
    edges.resize(static_cast<size_t>(n));
    std::vector<Eigen::Vector2d> ground(n);
    for (int i = 0; i < n; ++i) ground[i] = Eigen::Vector2d(points[i].x(), points[i].z());
    const GridIndex grid(ground, std::max(radius, 1e-3));
    std::vector<int> near;
    for (int i = 0; i < n; ++i) {
      grid.Query(ground[i], radius, &near);
      for (int j : near)
        if (j > i) consider(i, j);
    }
  }
  std::vector<std::vector<int>> members(n);
  for (int i = 0; i < n; ++i) members[sets.Find(i)].push_back(i);  // ascending in a component
  std::vector<std::vector<const LaplacianAnchor*>> anchors_of(n);
  for (const LaplacianAnchor& a : anchors) anchors_of[sets.Find(a.node)].push_back(&a);

  std::vector<Eigen::Vector3d>& refined = *out;
  refined = points;
  std::vector<int> local(n, -1);
  for (int root = 0; root < n; ++root) {
    if (anchors_of[root].empty()) continue;  // no anchor: the component keeps its positions
    const std::vector<int>& m = members[root];
    std::vector<Eigen::Vector3d> p;
    std::vector<int> ag;
    for (size_t k = 0; k < m.size(); ++k) {
      local[m[k]] = static_cast<int>(k);
      p.push_back(points[m[k]]);
      ag.push_back(agent[m[k]]);
    }
    std::vector<LaplacianAnchor> la;
    for (const LaplacianAnchor* a : anchors_of[root]) la.push_back({local[a->node], a->target});
    std::vector<std::vector<std::pair<int, double>>> le(m.size());
    for (int i : m)
      for (const auto& [j, w] : edges[i]) le[local[i]].emplace_back(local[j], w);
    const std::vector<Eigen::Vector3d> r = static_cast<int>(m.size()) <= kDenseComponent
                                               ? DenseComponent(p, le, la, params)
                                               : SparseRefine(p, le, la, params);
    for (size_t k = 0; k < m.size(); ++k) refined[m[k]] = r[k];
  }
}

// LaplacianRefine with the buffers *ws.
void Refine(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& agent,
            const std::vector<LaplacianAnchor>& anchors, const LaplacianParams& params, Buffers* ws,
            std::vector<Eigen::Vector3d>* refined) {
  CDKF_CHECK(agent.size() == points.size());
  std::vector<char>& anchored = ws->anchored;
  anchored.assign(points.size(), 0);
  for (const LaplacianAnchor& a : anchors) {
    CDKF_CHECK(a.node >= 0 && a.node < static_cast<int>(points.size()));
    CDKF_CHECK(!anchored[static_cast<size_t>(a.node)]);
    anchored[static_cast<size_t>(a.node)] = 1;
  }
  if (params.min_edge_weight > 0 && params.edge_scale > 0 && params.min_edge_weight < 1) {
    SparsifiedRefine(points, agent, anchors, params, ws, refined);
    return;
  }
  *refined = DenseRefine(points, agent, anchors, params);
}

}  // namespace

std::vector<Eigen::Vector3d> LaplacianRefine(const std::vector<Eigen::Vector3d>& points,
                                             const std::vector<int>& agent,
                                             const std::vector<LaplacianAnchor>& anchors,
                                             const LaplacianParams& params) {
  Buffers ws;
  std::vector<Eigen::Vector3d> refined;
  Refine(points, agent, anchors, params, &ws, &refined);
  return refined;
}

void LaplacianRefine(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& agent,
                     const std::vector<LaplacianAnchor>& anchors, const LaplacianParams& params,
                     LaplacianWorkspace* ws, std::vector<Eigen::Vector3d>* refined) {
  Refine(points, agent, anchors, params, WorkspaceAccess::Of(ws), refined);
}

}  // namespace cdkf
