// EvaluatedData: what an evaluation was made of, so that two evaluations are compared only when
// they evaluated the same data the same way. cdkf gate (a baseline against this evaluation) and
// cdkf compare (each run against the first) both decide through DataDifferences.
//
// A field a document does not record is unknown (empty, NaN, -1, no per-sequence entry) and is
// not compared: evaluations stored before a field was recorded still compare on the others. A
// content fingerprint of the inputs (issue 30 item 1), once runs record one, is one more field.
//
// Pure; no I/O. Thread-compatible.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace cdkf::dataset {

// One evaluated sequence.
struct EvaluatedSequence {
  int64_t frames = -1;    // [count] frames evaluated; -1 unknown (the stored document has none)
  int64_t gt_boxes = -1;  // [count] ground-truth boxes counted (tp + fn); -1 unknown
};

struct EvaluatedData {
  std::string protocol;      // "3d" | "ab3dmot"; "" unknown
  double iou = NAN;          // [1] the IoU threshold of a match; NaN unknown
  std::string object_class;  // "car", or the classes joined by ',' ("car,pedestrian"); "" unknown
  int64_t sequences = -1;    // [count] evaluated sequences; -1 unknown
  int64_t frames = -1;       // [count] frames of the whole input; -1 unknown
  // The evaluated sequences by name, when the document names them.
  std::optional<std::map<std::string, EvaluatedSequence>> per_sequence;
  std::string input_fingerprint;   // a content fingerprint of the inputs; "" unknown
  std::string labels_fingerprint;  // a content fingerprint of the ground truth; "" unknown

  // "protocol 3d, IoU 0.25, 3 sequences, 120 frames, class car" ('?' for what is unknown).
  std::string Describe() const;
  // {"protocol", "iou", "sequences", "frames", "class"}, null for what is unknown
  // (schema/json/gate.schema.json's "evaluated").
  nlohmann::json ToJson() const;
  // Nothing known that could be compared.
  bool AllUnknown() const;
};

// The differences of the fields both know, each named with a's value first: "protocol ab3dmot vs
// 3d", "IoU 0.25 vs 0.5", "class car vs car,pedestrian", "3 vs 2 sequences (0002 only in
// <a_name>)", "sequences differ (0001 only in <a_name>; 0007 only in <b_name>)", "120 vs 80
// frames", "sequence 0001: 120 vs 80 frames", "sequence 0001: 512 vs 498 ground-truth boxes",
// "input fingerprint 3fa2... vs 9c01...". Empty when they agree.
std::vector<std::string> DataDifferences(const EvaluatedData& a, const EvaluatedData& b,
                                         const std::string& a_name = "the first",
                                         const std::string& b_name = "the second");

// The differences joined by "; ".
std::string JoinDifferences(const std::vector<std::string>& differences);

// Of a stored evaluation document (cdkf-server's: iou, class, overall.<protocol>, per_sequence:
// {sequence: {protocol: summary}}) evaluated in `protocol`, of a run of `frames` frames (-1
// unknown). The ground-truth boxes of a sequence are tp + fn of its `protocol` block (the
// boxes the evaluation counts do not depend on the tracker); its frames are unknown (not stored).
// A document without "class" evaluated cars.
EvaluatedData EvaluatedOfStored(const nlohmann::json& evaluation, const std::string& protocol,
                                int64_t frames);

}  // namespace cdkf::dataset
