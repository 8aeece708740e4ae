#include "cdkf/storage/input_codec.h"

#include <openssl/evp.h>

#include <cmath>
#include <map>
#include <new>
#include <unordered_map>

#include "compact_bytes.h"

namespace cdkf::storage {

namespace {

using internal::ByteReader;
using internal::ByteWriter;

constexpr uint64_t kManifestVersion = 1;
constexpr uint64_t kAgentPart = 1;
constexpr uint64_t kGroundTruthPart = 2;
constexpr uint64_t kLateAgentPart = 3;  // an agent part with its age
constexpr uint64_t kHasGroundTruth = 1;
constexpr uint64_t kHasGroundTruthPart = 2;
// The most bytes a stored part or manifest inflates to: far above a frame of the server's
// largest limits, far below what a corrupt length could make a reader allocate.
constexpr size_t kMaxInflatedBytes = size_t{256} << 20;
// The fewest bytes an element of a column-wise list takes (one byte per field).
constexpr size_t kDetectionMinBytes = 14;
constexpr size_t kGroundTruthMinBytes = 18;

std::string AgentPart(const tracker::AgentFrame& a) {
  ByteWriter w;
  // An agent in time keeps the encoding that parts had before ages, so its parts are shared with
  // the runs stored before.
  const bool late = a.age != 0 || std::signbit(a.age);
  w.Varint(late ? kLateAgentPart : kAgentPart);
  w.Real(a.ego_T_agent.tx);
  w.Real(a.ego_T_agent.tz);
  w.Real(a.ego_T_agent.yaw);
  if (late) w.Real(a.age);
  const auto& dets = a.detections;
  w.Varint(dets.size());
  // Column by column: values of one field are alike, which deflate finds.
  for (double tracker::Detection::*f :
       {&tracker::Detection::score, &tracker::Detection::alpha, &tracker::Detection::x1,
        &tracker::Detection::y1, &tracker::Detection::x2, &tracker::Detection::y2})
    for (const tracker::Detection& d : dets) w.Real(d.*f);
  for (double Box3D::*f :
       {&Box3D::x, &Box3D::y, &Box3D::z, &Box3D::l, &Box3D::w, &Box3D::h, &Box3D::yaw})
    for (const tracker::Detection& d : dets) w.Real(d.box.*f);
  for (const tracker::Detection& d : dets) w.Signed(d.type);
  return w.Take();
}

std::string GroundTruthPart(const std::vector<eval::TrackingObject>& gt) {
  ByteWriter w;
  w.Varint(kGroundTruthPart);
  w.Varint(gt.size());
  for (const eval::TrackingObject& g : gt) w.Signed(g.frame);
  for (const eval::TrackingObject& g : gt) w.Signed(g.track_id);
  std::vector<const std::string*> names;
  std::map<std::string_view, uint64_t> index;
  for (const eval::TrackingObject& g : gt) {
    if (index.emplace(g.type, names.size()).second) names.push_back(&g.type);
  }
  w.Varint(names.size());
  for (const std::string* n : names) w.Bytes(*n);
  for (const eval::TrackingObject& g : gt) w.Varint(index.at(g.type));
  for (const eval::TrackingObject& g : gt) w.Signed(g.truncation);
  for (const eval::TrackingObject& g : gt) w.Signed(g.occlusion);
  for (double eval::TrackingObject::*f :
       {&eval::TrackingObject::alpha, &eval::TrackingObject::x1, &eval::TrackingObject::y1,
        &eval::TrackingObject::x2, &eval::TrackingObject::y2, &eval::TrackingObject::score})
    for (const eval::TrackingObject& g : gt) w.Real(g.*f);
  for (double Box3D::*f :
       {&Box3D::x, &Box3D::y, &Box3D::z, &Box3D::l, &Box3D::w, &Box3D::h, &Box3D::yaw})
    for (const eval::TrackingObject& g : gt) w.Real(g.box.*f);
  return w.Take();
}

Status DecodeAgentPart(ByteReader& r, bool late, tracker::AgentFrame* a) {
  CDKF_RETURN_IF_ERROR(r.Real(&a->ego_T_agent.tx, "ego_T_agent.tx"));
  CDKF_RETURN_IF_ERROR(r.Real(&a->ego_T_agent.tz, "ego_T_agent.tz"));
  CDKF_RETURN_IF_ERROR(r.Real(&a->ego_T_agent.yaw, "ego_T_agent.yaw"));
  a->age = 0;
  if (late) CDKF_RETURN_IF_ERROR(r.Real(&a->age, "age"));
  size_t n = 0;
  CDKF_RETURN_IF_ERROR(r.Count(&n, kDetectionMinBytes, "the detection count"));
  a->detections.assign(n, tracker::Detection{});
  auto& dets = a->detections;
  for (double tracker::Detection::*f :
       {&tracker::Detection::score, &tracker::Detection::alpha, &tracker::Detection::x1,
        &tracker::Detection::y1, &tracker::Detection::x2, &tracker::Detection::y2})
    for (tracker::Detection& d : dets) CDKF_RETURN_IF_ERROR(r.Real(&(d.*f), "a detection field"));
  for (double Box3D::*f :
       {&Box3D::x, &Box3D::y, &Box3D::z, &Box3D::l, &Box3D::w, &Box3D::h, &Box3D::yaw})
    for (tracker::Detection& d : dets) CDKF_RETURN_IF_ERROR(r.Real(&(d.box.*f), "a detection box"));
  for (tracker::Detection& d : dets)
    CDKF_RETURN_IF_ERROR(r.Int(&d.type, INT32_MIN, INT32_MAX, "a detection type"));
  return r.ExpectEnd();
}

Status DecodeGroundTruthPart(ByteReader& r, std::vector<eval::TrackingObject>* out) {
  size_t n = 0;
  CDKF_RETURN_IF_ERROR(r.Count(&n, kGroundTruthMinBytes, "the ground-truth count"));
  out->assign(n, eval::TrackingObject{});
  auto& gt = *out;
  for (eval::TrackingObject& g : gt)
    CDKF_RETURN_IF_ERROR(r.Int(&g.frame, INT32_MIN, INT32_MAX, "a ground-truth frame"));
  for (eval::TrackingObject& g : gt)
    CDKF_RETURN_IF_ERROR(r.Int(&g.track_id, INT32_MIN, INT32_MAX, "a ground-truth id"));
  size_t n_names = 0;
  CDKF_RETURN_IF_ERROR(r.Count(&n_names, 1, "the type-name count"));
  std::vector<std::string> names(n_names);
  for (std::string& s : names) CDKF_RETURN_IF_ERROR(r.Bytes(&s, "a type name"));
  for (eval::TrackingObject& g : gt) {
    size_t k = 0;
    CDKF_RETURN_IF_ERROR(r.Index(&k, n_names, "a ground-truth type name"));
    g.type = names[k];
  }
  for (eval::TrackingObject& g : gt)
    CDKF_RETURN_IF_ERROR(r.Int(&g.truncation, INT32_MIN, INT32_MAX, "a truncation"));
  for (eval::TrackingObject& g : gt)
    CDKF_RETURN_IF_ERROR(r.Int(&g.occlusion, INT32_MIN, INT32_MAX, "an occlusion"));
  for (double eval::TrackingObject::*f :
       {&eval::TrackingObject::alpha, &eval::TrackingObject::x1, &eval::TrackingObject::y1,
        &eval::TrackingObject::x2, &eval::TrackingObject::y2, &eval::TrackingObject::score})
    for (eval::TrackingObject& g : gt)
      CDKF_RETURN_IF_ERROR(r.Real(&(g.*f), "a ground-truth field"));
  for (double Box3D::*f :
       {&Box3D::x, &Box3D::y, &Box3D::z, &Box3D::l, &Box3D::w, &Box3D::h, &Box3D::yaw})
    for (eval::TrackingObject& g : gt)
      CDKF_RETURN_IF_ERROR(r.Real(&(g.box.*f), "a ground-truth box"));
  return r.ExpectEnd();
}

// The batch's distinct parts, by canonical bytes: the index of each in EncodedInput::parts.
class PartTable {
 public:
  explicit PartTable(EncodedInput* out) : out_(out) {}
  uint64_t Add(std::string canonical) {
    std::string sha = Sha256(canonical);
    const auto [it, added] = index_.emplace(sha, out_->parts.size());
    if (added) out_->parts.push_back(InputPart{std::move(sha), internal::Deflate(canonical)});
    return it->second;
  }

 private:
  EncodedInput* out_;
  std::unordered_map<std::string, uint64_t> index_;
};

}  // namespace

std::string Sha256(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  // EVP_Digest fails only when OpenSSL cannot allocate its context.
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &n, EVP_sha256(), nullptr) != 1) {
    throw std::bad_alloc();
  }
  return std::string(reinterpret_cast<const char*>(digest), n);
}

EncodedInput EncodeInput(const std::vector<FrameInput>& frames) {
  EncodedInput out;
  out.frames = static_cast<int64_t>(frames.size());
  PartTable parts(&out);
  std::vector<std::string_view> sequences;
  std::map<std::string_view, uint64_t> sequence_index;
  for (const FrameInput& f : frames) {
    if (sequence_index.emplace(f.sequence, sequences.size()).second) {
      sequences.push_back(f.sequence);
    }
  }
  ByteWriter m;
  m.Varint(kManifestVersion);
  m.Varint(frames.size());
  m.Varint(sequences.size());
  for (std::string_view s : sequences) m.Bytes(s);
  for (const FrameInput& f : frames) {
    m.Varint(sequence_index.at(f.sequence));
    m.Signed(f.frame);
    m.Real(f.timestamp);
    const bool gt_part = f.has_ground_truth || !f.ground_truth.empty();
    m.Varint((f.has_ground_truth ? kHasGroundTruth : 0) | (gt_part ? kHasGroundTruthPart : 0));
    m.Varint(f.agents.size());
    for (const tracker::AgentFrame& a : f.agents) m.Varint(parts.Add(AgentPart(a)));
    if (gt_part) m.Varint(parts.Add(GroundTruthPart(f.ground_truth)));
  }
  out.manifest = internal::Deflate(m.bytes());
  return out;
}

Result<std::vector<FrameInput>> DecodeInput(std::string_view manifest,
                                            const std::vector<InputPart>& parts,
                                            const std::string& what) {
  // Each part once, whatever the number of frames that name it.
  std::vector<std::string> canonical(parts.size());
  std::vector<bool> inflated(parts.size(), false);
  auto part = [&](uint64_t k) -> Result<std::string_view> {
    if (!inflated[k]) {
      const std::string at = what + ": input part " + std::to_string(k);
      CDKF_ASSIGN_OR_RETURN(canonical[k], internal::Inflate(parts[k].data, kMaxInflatedBytes, at));
      if (Sha256(canonical[k]) != parts[k].sha256) {
        return Status::Corruption(at + ": its bytes do not hash to its SHA-256");
      }
      inflated[k] = true;
    }
    return std::string_view(canonical[k]);
  };

  CDKF_ASSIGN_OR_RETURN(std::string raw,
                        internal::Inflate(manifest, kMaxInflatedBytes, what + ": input manifest"));
  ByteReader r(raw, what + ": input manifest");
  uint64_t version = 0;
  CDKF_RETURN_IF_ERROR(r.Varint(&version, "the version"));
  if (version != kManifestVersion) {
    return r.Corrupt("version " + std::to_string(version) + ", this build reads version " +
                     std::to_string(kManifestVersion));
  }
  size_t n_frames = 0, n_sequences = 0;
  CDKF_RETURN_IF_ERROR(r.Count(&n_frames, 5, "the frame count"));
  CDKF_RETURN_IF_ERROR(r.Count(&n_sequences, 1, "the sequence count"));
  std::vector<std::string> sequences(n_sequences);
  for (std::string& s : sequences) CDKF_RETURN_IF_ERROR(r.Bytes(&s, "a sequence name"));
  // The part a frame names next, read up to its kind, which must be `kind`.
  // (kind_or is a second kind the part may be, 0 for none; *got the kind it is.)
  auto next_part = [&](uint64_t kind, uint64_t kind_or, const char* kind_name,
                       uint64_t* got) -> Result<ByteReader> {
    size_t k = 0;
    CDKF_RETURN_IF_ERROR(r.Index(&k, parts.size(), "a part"));
    CDKF_ASSIGN_OR_RETURN(std::string_view bytes, part(k));
    ByteReader p(bytes, what + ": input part " + std::to_string(k));
    CDKF_RETURN_IF_ERROR(p.Varint(got, "the kind"));
    if (*got != kind && (kind_or == 0 || *got != kind_or)) {
      return p.Corrupt(std::string("is not ") + kind_name + " (kind " + std::to_string(*got) + ")");
    }
    return p;
  };
  std::vector<FrameInput> frames(n_frames);
  for (FrameInput& f : frames) {
    size_t s = 0;
    CDKF_RETURN_IF_ERROR(r.Index(&s, n_sequences, "a sequence name"));
    f.sequence = sequences[s];
    CDKF_RETURN_IF_ERROR(r.Int(&f.frame, INT32_MIN, INT32_MAX, "a frame number"));
    CDKF_RETURN_IF_ERROR(r.Real(&f.timestamp, "a timestamp"));
    uint64_t flags = 0;
    CDKF_RETURN_IF_ERROR(r.Varint(&flags, "the flags"));
    if (flags > (kHasGroundTruth | kHasGroundTruthPart)) {
      return r.Corrupt("unknown flags " + std::to_string(flags));
    }
    f.has_ground_truth = (flags & kHasGroundTruth) != 0;
    size_t n_agents = 0;
    CDKF_RETURN_IF_ERROR(r.Count(&n_agents, 1, "the agent count"));
    f.agents.resize(n_agents);
    for (tracker::AgentFrame& a : f.agents) {
      uint64_t kind = 0;
      CDKF_ASSIGN_OR_RETURN(ByteReader p,
                            next_part(kAgentPart, kLateAgentPart, "an agent's part", &kind));
      CDKF_RETURN_IF_ERROR(DecodeAgentPart(p, kind == kLateAgentPart, &a));
    }
    if ((flags & kHasGroundTruthPart) != 0) {
      uint64_t kind = 0;
      CDKF_ASSIGN_OR_RETURN(ByteReader p,
                            next_part(kGroundTruthPart, 0, "a ground-truth part", &kind));
      CDKF_RETURN_IF_ERROR(DecodeGroundTruthPart(p, &f.ground_truth));
    }
  }
  CDKF_RETURN_IF_ERROR(r.ExpectEnd());
  return frames;
}

EncodedInput MigrateLegacyInput(std::string_view bytes) {
  Result<std::vector<FrameInput>> frames = DecodeLegacyFrames(bytes);
  if (frames.ok()) return EncodeInput(*frames);
  EncodedInput kept;
  kept.parts.push_back(InputPart{Sha256(bytes), internal::Deflate(bytes)});
  return kept;
}

Result<std::vector<FrameInput>> DecodeStoredInput(std::string_view manifest,
                                                  const std::vector<InputPart>& parts,
                                                  const std::string& what) {
  if (!manifest.empty()) return DecodeInput(manifest, parts, what);
  if (parts.size() != 1) {
    return Status::Corruption(what + ": an input without a manifest has " +
                              std::to_string(parts.size()) + " parts, not the one kept");
  }
  CDKF_ASSIGN_OR_RETURN(std::string bytes,
                        internal::Inflate(parts[0].data, kMaxInflatedBytes, what));
  Result<std::vector<FrameInput>> frames = DecodeLegacyFrames(bytes);
  if (!frames.ok()) {
    return frames.status().WithPrefix(what + ": the input stored by a version before schema 8");
  }
  return frames;
}

}  // namespace cdkf::storage
