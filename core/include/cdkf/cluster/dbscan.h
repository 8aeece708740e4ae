// DBSCAN (Ester et al. 1996) over 3D points with the Euclidean distance.
//
// A point is a core point when at least `min_points` points (itself included) lie within `eps`
// of it. Clusters are the connected sets of core points (within eps of each other) together with
// the border points within eps of a core point; other points are noise. With min_points == 1
// every point is a core point, so clusters are the connected components of the eps-graph.
//
// Deterministic: clusters are numbered 0, 1, ... in the order of their lowest-index core point;
// a border point reachable from several clusters joins the lowest-numbered one. Pure function;
// thread-safe. Neighbours come from a GridIndex with cells of eps over (x, z), so a scene of
// bounded density costs O(n log n) (the labels equal the all-pairs definition exactly).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <memory>
#include <vector>

namespace cdkf {

constexpr int kDbscanNoise = -1;

// Returns one label per point: a cluster index >= 0, or kDbscanNoise.
// REQUIRES: eps >= 0, min_points >= 1.
std::vector<int> Dbscan(const std::vector<Eigen::Vector3d>& points, double eps, int min_points);

// Scratch buffers of Dbscan, kept by a caller that clusters one frame after another and reused
// across calls. Holds nothing that carries over from one call to the next. Opaque (the buffers
// are defined in dbscan.cpp) and move-only; a moved-from workspace can be used again.
// Thread-compatible: one call at a time per workspace.
class DbscanWorkspace {
 public:
  DbscanWorkspace();
  ~DbscanWorkspace();
  DbscanWorkspace(DbscanWorkspace&&) noexcept;
  DbscanWorkspace& operator=(DbscanWorkspace&&) noexcept;

  struct Buffers;  // defined only in the .cpp: the buffers stay out of this header

 private:
  friend struct WorkspaceAccess;
  std::unique_ptr<Buffers> buffers_;
};

// The same, writing the labels to *labels and using *ws for scratch.
void Dbscan(const std::vector<Eigen::Vector3d>& points, double eps, int min_points,
            DbscanWorkspace* ws, std::vector<int>* labels);

}  // namespace cdkf
