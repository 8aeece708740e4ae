// MunkresAssignment: a port of the munkres.py (Brian Clapper's Munkres / Kuhn-Munkres) that the
// KITTI tracking devkit and AB3DMOT's evaluate.py bundle, step for step, so that equal-cost
// alternatives resolve the way the published evaluator resolves them.
//
// Pure function; safe to call from any thread.
#pragma once

#include <vector>

#include "cdkf/assoc/hungarian.h"

namespace cdkf {

// `cost` is rows x cols (row-major vector of rows; all rows of equal length). The matrix is padded
// with zeros to a square, solved, and the starred pairs inside the original matrix are returned in
// row-major order (so min(rows, cols) pairs when the matrix is not empty).
// REQUIRES: every entry is finite.
std::vector<Assignment> MunkresAssignment(const std::vector<std::vector<double>>& cost);

}  // namespace cdkf
