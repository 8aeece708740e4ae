// The DDS adapter's checks of what comes from the wire (dds.h): a batch's values and names, and
// the identities of client partitions.
#include <cctype>
#include <cmath>

#include "cdkf/transport/dds.h"

namespace cdkf::transport {

namespace {

// The evaluation allocates per frame index, so an index from the wire is bounded (the largest
// frame number the dataset/ readers accept too).
constexpr int32_t kMaxFrameIndex = 999999;
constexpr size_t kMaxSequenceName = 128;

}  // namespace

// A sequence name becomes a file name (cdkf export writes <sequence>.txt) and a JSON key of the
// evaluation, so it is printable ASCII without path separators: neither a path nor UTF-8 output
// can be broken by it; so is an agent name, a folder of `cdkf track --mode single`. The error shows
// the name with other bytes as \xNN.
Status CheckPlainName(const std::string& name, const std::string& where, const std::string& what) {
  bool plain = !name.empty() && name.size() <= kMaxSequenceName && name != "." && name != "..";
  std::string shown;
  for (const char ch : name.substr(0, kMaxSequenceName)) {
    const auto c = static_cast<unsigned char>(ch);
    const bool printable = c > 0x20 && c < 0x7f;
    plain = plain && printable && c != '/' && c != '\\';
    static const char kHex[] = "0123456789abcdef";
    shown += printable ? std::string(1, ch) : std::string("\\x") + kHex[c >> 4] + kHex[c & 15];
  }
  if (plain) return Status::Ok();
  if (name.size() > kMaxSequenceName) shown += "...";
  return Status::InvalidArgument(where + ": '" + shown + "' is not " + what + " (1 to " +
                                 std::to_string(kMaxSequenceName) +
                                 " printable ASCII characters, no '/' or '\\', not . or ..)");
}

Status ValidateFrameBatch(const FrameBatch& batch) {
  // Field paths ("frames[3].agents[1].detections[7].box") are built only for an error: a batch
  // has hundreds of boxes (benchmarks/README.md, "Core, evaluation and storage: measurements
  // behind the design").
  auto fw = [](size_t i) { return "frames[" + std::to_string(i) + "]"; };
  auto aw = [&](size_t i, size_t j) { return fw(i) + ".agents[" + std::to_string(j) + "]"; };
  auto dw = [&](size_t i, size_t j, size_t k) {
    return aw(i, j) + ".detections[" + std::to_string(k) + "]";
  };
  auto check_box = [](const Box3D& b, const auto& where) -> Status {
    auto r = Box3D::Make(b.x, b.y, b.z, b.l, b.w, b.h, b.yaw);
    return r.ok() ? Status::Ok() : r.status().WithPrefix(where());
  };
  for (size_t i = 0; i < batch.frames.size(); ++i) {
    const Frame& f = batch.frames[i];
    CDKF_RETURN_IF_ERROR(CheckPlainName(f.sequence, fw(i) + ".sequence", "a sequence name"));
    if (f.frame < 0) return Status::InvalidArgument(fw(i) + ".frame: negative");
    if (f.frame > kMaxFrameIndex) {
      return Status::InvalidArgument(fw(i) + ".frame: " + std::to_string(f.frame) +
                                     " is beyond the largest frame index " +
                                     std::to_string(kMaxFrameIndex));
    }
    if (!std::isfinite(f.timestamp)) {
      return Status::InvalidArgument(fw(i) + ".timestamp: not finite");
    }
    if (!f.has_ground_truth && !f.ground_truth.empty()) {
      return Status::InvalidArgument(fw(i) +
                                     ".ground_truth: boxes given but has_ground_truth is false");
    }
    for (size_t j = 0; j < f.agents.size(); ++j) {
      const AgentFrame& a = f.agents[j];
      for (size_t k = 0; k < 16; ++k) {
        if (!std::isfinite(a.ego_T_agent[k])) {
          return Status::InvalidArgument(aw(i, j) + ".ego_T_agent[" + std::to_string(k) +
                                         "]: not finite");
        }
      }
      // The translation moves boxes: within the bound of a box centre (kMaxBoxCoordinate).
      for (const size_t k : {3u, 7u, 11u}) {
        if (std::abs(a.ego_T_agent[k]) > kMaxBoxCoordinate) {
          return Status::InvalidArgument(aw(i, j) + ".ego_T_agent[" + std::to_string(k) +
                                         "]: " + std::to_string(a.ego_T_agent[k]) +
                                         " m, beyond the bound of 1e7 m");
        }
      }
      if (!std::isfinite(a.age) || a.age < 0 || a.age > kMaxAgentAge) {
        return Status::InvalidArgument(aw(i, j) + ".age: " + std::to_string(a.age) +
                                       " s, must be in [0, " + std::to_string(kMaxAgentAge) +
                                       "] (how long before the frame's timestamp the boxes were "
                                       "captured)");
      }
      for (size_t k = 0; k < a.detections.size(); ++k) {
        CDKF_RETURN_IF_ERROR(check_box(a.detections[k].box, [&] { return dw(i, j, k) + ".box"; }));
        if (!std::isfinite(a.detections[k].score)) {
          return Status::InvalidArgument(dw(i, j, k) + ".score: not finite");
        }
      }
    }
    for (size_t k = 0; k < f.ground_truth.size(); ++k) {
      CDKF_RETURN_IF_ERROR(check_box(f.ground_truth[k].box, [&] {
        return fw(i) + ".ground_truth[" + std::to_string(k) + "].box";
      }));
    }
  }
  return Status::Ok();
}

// ---- Client partitions ---------------------------------------------------------------------

Status CheckIdentityName(const std::string& name, const std::string& where) {
  bool ok = !name.empty() && name.size() <= 64;
  for (const char c : name) {
    ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-');
  }
  if (ok) return Status::Ok();
  std::string shown;
  for (const char c : name.substr(0, 80)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      shown += c;
    } else {
      static constexpr char kHex[] = "0123456789abcdef";
      shown += std::string("\\x") + kHex[u >> 4] + kHex[u & 15];
    }
  }
  return Status::InvalidArgument(where + ": '" + shown +
                                 "' is not an identity (1 to 64 letters, digits, '.', '_', '-')");
}

std::string ClientPartition(const std::string& base, const std::string& identity) {
  return base + "/" + identity;
}

std::string IdentityOfPartition(const std::string& base, const std::string& partition) {
  if (partition.size() <= base.size() + 1 || partition.compare(0, base.size(), base) != 0 ||
      partition[base.size()] != '/') {
    return "";
  }
  std::string identity = partition.substr(base.size() + 1);
  return CheckIdentityName(identity, "").ok() ? identity : "";
}

}  // namespace cdkf::transport
