// Where the Python module's per-sequence inputs come from: a folder of <sequence>.txt files (read
// by the CLI's readers), or arrays already turned into a file's lines (convert.h). The lines are
// made with the GIL held; parsing, tracking and evaluation then run without it.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "convert.h"

namespace cdkf::python {

// One source of <sequence>.txt files.
class Source {
 public:
  // `object` is a folder (str) or a mapping of sequence name to a matrix (detections) or to a
  // (matrix, types) pair (labels, results); `name` is how errors call it ("labels", ...).
  static Source FromPython(const py::handle& object, const std::string& name,
                           std::optional<dataset::TrackingFileKind> kind);
  bool is_folder() const { return !folder_.empty(); }
  const std::string& folder() const { return folder_; }
  // The lines of a sequence given as arrays; nullptr when the mapping has no such sequence.
  const std::vector<std::string>* LinesOf(const std::string& sequence) const;
  // Where the sequence's errors point: "<folder>/<seq>.txt" or "<name>['<seq>']".
  std::string WhereOf(const std::string& sequence) const;

  Result<std::vector<dataset::DetectionRow>> Detections(const std::string& sequence) const;
  // A missing label sequence is NotFound (as a missing label file), a missing result one empty.
  Result<std::vector<eval::TrackingObject>> Tracking(const std::string& sequence,
                                                     dataset::TrackingFileKind kind) const;
  // Whether the sequence has a file or an entry.
  bool Has(const std::string& sequence) const;

 private:
  std::string name_;
  std::string folder_;
  std::map<std::string, std::vector<std::string>> lines_;
};

// A seqmap given as a file path (str) or as a sequence of (name, first, last).
std::vector<dataset::SeqmapEntry> SeqmapOf(const py::handle& object);

}  // namespace cdkf::python
