#include "cdkf/dataset/evaluated_data.h"

#include <cmath>
#include <cstdio>

namespace cdkf::dataset {

namespace {

using nlohmann::json;

std::string Shortest(double v) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.15g", v);
  return buf;
}

// At most this many sequences are named in one difference; the rest are counted.
constexpr size_t kMaxNamed = 5;

std::string NameList(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < kMaxNamed; ++i) s += (i == 0 ? "" : ", ") + names[i];
  if (names.size() > kMaxNamed) s += " and " + std::to_string(names.size() - kMaxNamed) + " more";
  return s;
}

int64_t IntOr(const json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_number_integer() ? j[key].get<int64_t>()
                                                                        : -1;
}

}  // namespace

std::string EvaluatedData::Describe() const {
  std::string d = "protocol " + (protocol.empty() ? std::string("?") : protocol);
  char iou_text[32];
  std::snprintf(iou_text, sizeof iou_text, "%g", iou);
  d += std::string(", IoU ") + (std::isfinite(iou) ? iou_text : "?");
  d += ", " + (sequences >= 0 ? std::to_string(sequences) : std::string("?")) + " sequences";
  d += ", " + (frames >= 0 ? std::to_string(frames) : std::string("?")) + " frames";
  if (!object_class.empty()) d += ", class " + object_class;
  return d;
}

json EvaluatedData::ToJson() const {
  return {{"protocol", protocol.empty() ? json(nullptr) : json(protocol)},
          {"iou", std::isfinite(iou) ? json(iou) : json(nullptr)},
          {"sequences", sequences >= 0 ? json(sequences) : json(nullptr)},
          {"frames", frames >= 0 ? json(frames) : json(nullptr)},
          {"class", object_class.empty() ? json(nullptr) : json(object_class)}};
}

bool EvaluatedData::AllUnknown() const {
  return protocol.empty() && !std::isfinite(iou) && sequences < 0 && frames < 0 && !per_sequence &&
         input_fingerprint.empty() && labels_fingerprint.empty();
}

std::vector<std::string> DataDifferences(const EvaluatedData& a, const EvaluatedData& b,
                                         const std::string& a_name, const std::string& b_name) {
  std::vector<std::string> out;
  if (!a.protocol.empty() && !b.protocol.empty() && a.protocol != b.protocol) {
    out.push_back("protocol " + a.protocol + " vs " + b.protocol);
  }
  if (std::isfinite(a.iou) && std::isfinite(b.iou) && std::abs(a.iou - b.iou) > 1e-12) {
    out.push_back("IoU " + Shortest(a.iou) + " vs " + Shortest(b.iou));
  }
  if (!a.object_class.empty() && !b.object_class.empty() && a.object_class != b.object_class) {
    out.push_back("class " + a.object_class + " vs " + b.object_class);
  }
  // The sequences: by name where both name them, else by count.
  std::vector<std::string> only_a, only_b;
  if (a.per_sequence && b.per_sequence) {
    for (const auto& [name, unused] : *a.per_sequence)
      if (!b.per_sequence->count(name)) only_a.push_back(name);
    for (const auto& [name, unused] : *b.per_sequence)
      if (!a.per_sequence->count(name)) only_b.push_back(name);
  }
  std::string which;
  if (!only_a.empty()) which += NameList(only_a) + " only in " + a_name;
  if (!only_b.empty())
    which += (which.empty() ? "" : "; ") + NameList(only_b) + " only in " + b_name;
  if (a.sequences >= 0 && b.sequences >= 0 && a.sequences != b.sequences) {
    out.push_back(std::to_string(a.sequences) + " vs " + std::to_string(b.sequences) +
                  " sequences" + (which.empty() ? "" : " (" + which + ")"));
  } else if (!which.empty()) {
    out.push_back("sequences differ (" + which + ")");
  }
  if (a.frames >= 0 && b.frames >= 0 && a.frames != b.frames) {
    out.push_back(std::to_string(a.frames) + " vs " + std::to_string(b.frames) + " frames");
  }
  if (a.per_sequence && b.per_sequence) {
    std::vector<std::string> frames, boxes;
    for (const auto& [name, sa] : *a.per_sequence) {
      const auto it = b.per_sequence->find(name);
      if (it == b.per_sequence->end()) continue;
      const EvaluatedSequence& sb = it->second;
      if (sa.frames >= 0 && sb.frames >= 0 && sa.frames != sb.frames) {
        frames.push_back("sequence " + name + ": " + std::to_string(sa.frames) + " vs " +
                         std::to_string(sb.frames) + " frames");
      }
      if (sa.gt_boxes >= 0 && sb.gt_boxes >= 0 && sa.gt_boxes != sb.gt_boxes) {
        boxes.push_back("sequence " + name + ": " + std::to_string(sa.gt_boxes) + " vs " +
                        std::to_string(sb.gt_boxes) + " ground-truth boxes");
      }
    }
    for (std::vector<std::string>* list : {&frames, &boxes}) {
      for (size_t i = 0; i < list->size() && i < kMaxNamed; ++i) out.push_back((*list)[i]);
      if (list->size() > kMaxNamed) {
        out.push_back("and " + std::to_string(list->size() - kMaxNamed) + " more sequences");
      }
    }
  }
  // Last: a different fingerprint says only that something differs, which the above may name.
  if (!a.input_fingerprint.empty() && !b.input_fingerprint.empty() &&
      a.input_fingerprint != b.input_fingerprint) {
    out.push_back("input fingerprint " + a.input_fingerprint.substr(0, 12) + "... vs " +
                  b.input_fingerprint.substr(0, 12) + "... (other detections or agents)");
  }
  if (!a.labels_fingerprint.empty() && !b.labels_fingerprint.empty() &&
      a.labels_fingerprint != b.labels_fingerprint) {
    out.push_back("labels fingerprint " + a.labels_fingerprint.substr(0, 12) + "... vs " +
                  b.labels_fingerprint.substr(0, 12) + "... (other ground truth)");
  }
  return out;
}

std::string JoinDifferences(const std::vector<std::string>& differences) {
  std::string s;
  for (const std::string& d : differences) s += (s.empty() ? "" : "; ") + d;
  return s;
}

EvaluatedData EvaluatedOfStored(const json& evaluation, const std::string& protocol,
                                int64_t frames) {
  EvaluatedData e;
  e.protocol = protocol;
  if (evaluation.is_object() && evaluation.contains("iou") && evaluation["iou"].is_number()) {
    e.iou = evaluation["iou"].get<double>();
  }
  e.frames = frames;
  e.object_class =
      evaluation.is_object() && evaluation.contains("class") && evaluation["class"].is_string()
          ? evaluation["class"].get<std::string>()
          : "car";  // the server evaluated cars before it recorded the class
  if (evaluation.is_object() && evaluation.contains("per_sequence") &&
      evaluation["per_sequence"].is_object()) {
    const json& per = evaluation["per_sequence"];
    e.sequences = static_cast<int64_t>(per.size());
    std::map<std::string, EvaluatedSequence> named;
    for (const auto& [name, block] : per.items()) {
      EvaluatedSequence s;
      if (block.is_object() && block.contains(protocol)) {
        const int64_t tp = IntOr(block[protocol], "tp"), fn = IntOr(block[protocol], "fn");
        if (tp >= 0 && fn >= 0) s.gt_boxes = tp + fn;
      }
      named[name] = s;
    }
    e.per_sequence = std::move(named);
  }
  // What the server received (server/input_fingerprint.h): the fingerprints, and each evaluated
  // sequence's frames. Documents of earlier servers have none.
  if (evaluation.is_object() && evaluation.contains("input") && evaluation["input"].is_object()) {
    const json& in = evaluation["input"];
    if (in.contains("sha256") && in["sha256"].is_string()) {
      e.input_fingerprint = in["sha256"].get<std::string>();
    }
    if (in.contains("labels") && in["labels"].is_object() && in["labels"].contains("sha256") &&
        in["labels"]["sha256"].is_string()) {
      e.labels_fingerprint = in["labels"]["sha256"].get<std::string>();
    }
    if (e.per_sequence && in.contains("sequences") && in["sequences"].is_object() &&
        in["sequences"].contains("list") && in["sequences"]["list"].is_array()) {
      for (const json& q : in["sequences"]["list"]) {
        if (!q.is_object() || !q.contains("name") || !q["name"].is_string()) continue;
        const auto it = e.per_sequence->find(q["name"].get<std::string>());
        if (it != e.per_sequence->end()) it->second.frames = IntOr(q, "frames");
      }
    }
  }
  return e;
}

}  // namespace cdkf::dataset
