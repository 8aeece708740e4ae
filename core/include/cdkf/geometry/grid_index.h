// GridIndex: a uniform grid over the ground plane for fixed-radius neighbour queries, the
// spatial gate that keeps association, fusion and clustering close to linear in the scene size.
//
// Points are 2-D (the Box3D ground plane x, z). Building sorts the points by cell, O(n log n);
// a query visits the (2 r / cell + 1)^2 cells that can hold points within r and tests each point
// there exactly, so with a cell near the typical radius and a bounded density it costs O(1 + k)
// for k results. Results are the exact set {j : |p_j - q| <= r}, in increasing index order.
// Points with a non-finite or huge coordinate (beyond 1e15 cells) sit in a list that every query
// tests, so nothing is ever missed. Immutable after construction; thread-safe to query.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace cdkf {

class GridIndex {
 public:
  // REQUIRES: cell > 0 and finite.
  GridIndex(const std::vector<Eigen::Vector2d>& points, double cell);

  // Appends to *out (cleared first) the indices j with |points[j] - q| <= radius, ascending.
  void Query(const Eigen::Vector2d& q, double radius, std::vector<int>* out) const;

  int size() const { return static_cast<int>(points_.size()); }

 private:
  struct Cell {
    int64_t ix, iz;
    int begin, end;  // range in order_
  };
  std::vector<Eigen::Vector2d> points_;
  double cell_;
  std::vector<int> order_;     // point indices sorted by (ix, iz, index)
  std::vector<Cell> cells_;    // sorted by (ix, iz)
  std::vector<int> outliers_;  // points outside the grid's range, tested by every query
};

}  // namespace cdkf
