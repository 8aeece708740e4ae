#include "inputs.h"

#include <pybind11/stl.h>

#include <filesystem>

namespace cdkf::python {

namespace {

// Python's repr of a sequence name, as errors write a mapping's key.
std::string Key(const std::string& name, const std::string& sequence) {
  return name + "['" + sequence + "']";
}

}  // namespace

Source Source::FromPython(const py::handle& object, const std::string& name,
                          std::optional<dataset::TrackingFileKind> kind) {
  Source s;
  s.name_ = name;
  if (py::isinstance<py::str>(object)) {
    s.folder_ = object.cast<std::string>();
    if (s.folder_.empty()) Raise(Status::InvalidArgument(name + ": an empty folder name"));
    if (!std::filesystem::is_directory(s.folder_)) {
      Raise(Status::InvalidArgument(name + ": '" + s.folder_ + "' is not a directory"));
    }
    return s;
  }
  if (!py::isinstance<py::dict>(object)) {
    Raise(Status::InvalidArgument(name + ": expected a folder or a dict of sequence name to " +
                                  (kind ? "(array, types)" : "array") + ", got " +
                                  py::str(py::type::of(object)).cast<std::string>()));
  }
  for (const auto& [key, value] : object.cast<py::dict>()) {
    if (!py::isinstance<py::str>(key)) {
      Raise(Status::InvalidArgument(name + ": a sequence name must be a str, got " +
                                    py::str(py::type::of(key)).cast<std::string>()));
    }
    const std::string sequence = key.cast<std::string>();
    const std::string where = Key(name, sequence);
    Result<std::vector<std::string>> lines = [&]() -> Result<std::vector<std::string>> {
      try {
        if (!kind) return DetectionLines(value.cast<Matrix>(), where);
        const py::tuple pair = value.cast<py::tuple>();
        if (pair.size() != 2) return Status::InvalidArgument(where + ": expected (array, types)");
        return TrackingLines(pair[0].cast<Matrix>(), pair[1].cast<std::vector<std::string>>(),
                             *kind, where);
      } catch (const py::cast_error&) {
        return Status::InvalidArgument(where + ": not an array of numbers" +
                                       std::string(kind ? " with a list of types" : ""));
      } catch (const py::error_already_set& e) {
        return Status::InvalidArgument(where + ": " + e.what());
      }
    }();
    if (!lines.ok()) Raise(lines.status());
    s.lines_[sequence] = std::move(*lines);
  }
  return s;
}

const std::vector<std::string>* Source::LinesOf(const std::string& sequence) const {
  const auto it = lines_.find(sequence);
  return it == lines_.end() ? nullptr : &it->second;
}

std::string Source::WhereOf(const std::string& sequence) const {
  return is_folder() ? (std::filesystem::path(folder_) / (sequence + ".txt")).string()
                     : Key(name_, sequence);
}

bool Source::Has(const std::string& sequence) const {
  if (!is_folder()) return LinesOf(sequence) != nullptr;
  std::error_code ec;
  return std::filesystem::exists(WhereOf(sequence), ec);
}

Result<std::vector<dataset::DetectionRow>> Source::Detections(const std::string& sequence) const {
  if (is_folder()) return dataset::ReadDetections(WhereOf(sequence));
  const std::vector<std::string>* lines = LinesOf(sequence);
  if (lines == nullptr) return std::vector<dataset::DetectionRow>{};
  return dataset::ParseDetections(*lines, WhereOf(sequence));
}

Result<std::vector<eval::TrackingObject>> Source::Tracking(const std::string& sequence,
                                                           dataset::TrackingFileKind kind) const {
  if (is_folder()) return dataset::ReadTrackingFile(WhereOf(sequence), kind);
  const std::vector<std::string>* lines = LinesOf(sequence);
  if (lines == nullptr) {
    if (kind == dataset::TrackingFileKind::kResults) return std::vector<eval::TrackingObject>{};
    return Status::NotFound(WhereOf(sequence) + ": no such sequence");
  }
  return dataset::ParseTrackingLines(*lines, WhereOf(sequence), kind);
}

std::vector<dataset::SeqmapEntry> SeqmapOf(const py::handle& object) {
  if (py::isinstance<py::str>(object)) {
    Result<std::vector<dataset::SeqmapEntry>> seqmap =
        dataset::ReadSeqmap(object.cast<std::string>());
    if (!seqmap.ok()) Raise(seqmap.status());
    return std::move(*seqmap);
  }
  // "SSSS empty FIRST LAST" lines, read by the seqmap file's parser.
  std::vector<std::string> lines;
  for (const py::handle& entry : object.cast<py::sequence>()) {
    const py::tuple t = entry.cast<py::tuple>();
    if (t.size() != 3) {
      Raise(Status::InvalidArgument("seqmap[" + std::to_string(lines.size()) +
                                    "]: expected (name, first, last)"));
    }
    lines.push_back(t[0].cast<std::string>() + " empty " + py::str(t[1]).cast<std::string>() + " " +
                    py::str(t[2]).cast<std::string>());
  }
  Result<std::vector<dataset::SeqmapEntry>> seqmap = dataset::ParseSeqmap(lines, "seqmap");
  if (!seqmap.ok()) Raise(seqmap.status());
  return std::move(*seqmap);
}

}  // namespace cdkf::python
