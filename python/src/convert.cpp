#include "convert.h"

#include <pybind11/stl.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <utility>

namespace cdkf::python {

namespace {

// The shortest text that reads back as `v`; "nan" / "inf" for what is not finite, which the
// readers refuse with the field's name.
void AppendShortest(double v, std::string* out) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, ec == std::errc() ? end : buf);
}

Status CheckShape(const Matrix& m, int columns, const std::string& where) {
  if (m.ndim() != 2 || m.shape(1) != columns) {
    std::string shape;
    for (py::ssize_t d = 0; d < m.ndim(); ++d)
      shape += (d ? ", " : "") + std::to_string(m.shape(d));
    return Status::InvalidArgument(where + ": expected rows of " + std::to_string(columns) +
                                   " columns, got an array of shape (" + shape + ")");
  }
  return Status::Ok();
}

}  // namespace

void Raise(const Status& status, int code) { throw Failure(code, status.message()); }

Result<std::vector<std::string>> DetectionLines(const Matrix& m, const std::string& where) {
  CDKF_RETURN_IF_ERROR(CheckShape(m, kDetectionColumns, where));
  const auto v = m.unchecked<2>();
  std::vector<std::string> lines(static_cast<size_t>(m.shape(0)));
  for (py::ssize_t r = 0; r < m.shape(0); ++r) {
    std::string& line = lines[static_cast<size_t>(r)];
    for (int c = 0; c < kDetectionColumns; ++c) {
      if (c > 0) line += ',';
      AppendShortest(v(r, c), &line);
    }
  }
  return lines;
}

Result<std::vector<std::string>> TrackingLines(const Matrix& m,
                                               const std::vector<std::string>& types,
                                               dataset::TrackingFileKind kind,
                                               const std::string& where) {
  CDKF_RETURN_IF_ERROR(CheckShape(m, kTrackingColumns, where));
  if (types.size() != static_cast<size_t>(m.shape(0))) {
    return Status::InvalidArgument(where + ": " + std::to_string(types.size()) + " types for " +
                                   std::to_string(m.shape(0)) + " rows");
  }
  const bool results = kind == dataset::TrackingFileKind::kResults;
  const auto v = m.unchecked<2>();
  std::vector<std::string> lines(types.size());
  for (py::ssize_t r = 0; r < m.shape(0); ++r) {
    const std::string& type = types[static_cast<size_t>(r)];
    if (type.empty() || type.find_first_of(" \t\r\n\v\f") != std::string::npos) {
      return Status::InvalidArgument(where + ":" + std::to_string(r + 1) + ": field 'type' (3): '" +
                                     type + "' is empty or holds a blank");
    }
    std::string& line = lines[static_cast<size_t>(r)];
    // frame id type truncated occluded alpha ... ry [score]
    for (int c = 0; c < kTrackingColumns; ++c) {
      if (c == kTrackingColumns - 1 && !results) break;
      if (c > 0) line += ' ';
      AppendShortest(v(r, c), &line);
      if (c == 1) line += ' ' + type;
    }
  }
  return lines;
}

void AppendObject(const eval::TrackingObject& o, TrackingRows* rows) {
  const Box3D& b = o.box;
  for (double x : {static_cast<double>(o.frame), static_cast<double>(o.track_id),
                   static_cast<double>(o.truncation), static_cast<double>(o.occlusion), o.alpha,
                   o.x1, o.y1, o.x2, o.y2, b.h, b.w, b.l, b.x, b.y, b.z, b.yaw, o.score}) {
    rows->values.push_back(x);
  }
  rows->types.push_back(o.type);
}

void AppendTrack(int frame, const tracker::TrackOutput& t, TrackingRows* rows) {
  AppendObject(dataset::ToResultObject(frame, t), rows);
}

py::tuple ToPython(TrackingRows rows) {
  const py::ssize_t n = static_cast<py::ssize_t>(rows.types.size());
  Matrix m({n, static_cast<py::ssize_t>(kTrackingColumns)});
  std::copy(rows.values.begin(), rows.values.end(), m.mutable_data());
  return py::make_tuple(std::move(m), py::cast(rows.types));
}

Matrix DetectionMatrix(const std::vector<dataset::DetectionRow>& rows) {
  Matrix m({static_cast<py::ssize_t>(rows.size()), static_cast<py::ssize_t>(kDetectionColumns)});
  double* out = m.mutable_data();
  for (const dataset::DetectionRow& r : rows) {
    const tracker::Detection& d = r.detection;
    for (double x :
         {static_cast<double>(r.frame), static_cast<double>(d.type), d.x1, d.y1, d.x2, d.y2,
          d.score, d.box.h, d.box.w, d.box.l, d.box.x, d.box.y, d.box.z, d.box.yaw, d.alpha}) {
      *out++ = x;
    }
  }
  return m;
}

}  // namespace cdkf::python
