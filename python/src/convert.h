// Numbers between numpy and the project's types for the Python module (_cdkf). Arrays come in as
// matrices of float64 in a file format's column order (the package's Python side builds them from
// its structured arrays, by field name) and are turned into that format's lines and parsed by the
// same reader as a file (dataset/kitti_io.h), so that an array is checked, and reads, exactly as
// the file it would be; numbers are written in their shortest exact form, so nothing is rounded.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::python {

namespace py = pybind11;

// A C-contiguous float64 matrix (numpy converts other numeric types on the way in).
using Matrix = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The columns of an AB3DMOT detection file, in its order.
inline constexpr int kDetectionColumns = 15;  // frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,ry,alpha
// The numeric columns of a KITTI tracking file (the type is apart), in this order:
// frame,id,truncated,occluded,alpha,x1,y1,x2,y2,h,w,l,x,y,z,ry,score.
inline constexpr int kTrackingColumns = 17;

// A failure that reaches Python as the package's exception of `code` (the CLI's exit codes:
// 2 bad input, 3 no server, 4 an error answer) with the CLI's message.
struct Failure : std::runtime_error {
  Failure(int exit_code, const std::string& message)
      : std::runtime_error(message), code(exit_code) {}
  int code;
};
// Throws the status's message as a Failure of `code`.
[[noreturn]] void Raise(const Status& status, int code = 2);

// The lines a matrix of detections reads as: InvalidArgument naming `where` and the row (from 1)
// for a matrix of the wrong shape.
Result<std::vector<std::string>> DetectionLines(const Matrix& m, const std::string& where);
// The same for a tracking matrix with its types (one per row; no blank in a type).
Result<std::vector<std::string>> TrackingLines(const Matrix& m,
                                               const std::vector<std::string>& types,
                                               dataset::TrackingFileKind kind,
                                               const std::string& where);

// Rows of parsed files as matrices (the copies are made with the GIL held).
struct TrackingRows {
  std::vector<double> values;  // row-major, kTrackingColumns a row
  std::vector<std::string> types;
};
void AppendObject(const eval::TrackingObject& o, TrackingRows* rows);
// A track as the result line cdkf track writes of it reads back (dataset::ToResultObject: the
// numbers at the file's six decimals, class name lower-cased, truncation and occlusion 0, the 2D
// box and alpha of its measurement), so that the arrays of cdkf.track are read_results of cdkf
// track's files, value for value, and evaluate as those files.
void AppendTrack(int frame, const tracker::TrackOutput& t, TrackingRows* rows);
py::tuple ToPython(TrackingRows rows);
Matrix DetectionMatrix(const std::vector<dataset::DetectionRow>& rows);

}  // namespace cdkf::python
