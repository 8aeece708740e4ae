// The input encoding of schema versions 2 to 7 (batch_inputs.input): what migration 008 reads
// to move a stored input into the content-addressed store, and what the tests write to make an
// old file.
#include <bit>
#include <cstdint>
#include <cstring>

#include "cdkf/storage/input_codec.h"

namespace cdkf::storage {

static_assert(
    std::endian::native == std::endian::little,
    "the legacy frame encoding writes the host's byte order and assumes it is little-endian");

namespace {

constexpr char kMagic[4] = {'C', 'D', 'K', 'F'};
constexpr uint8_t kVersion = 1;

class Writer {
 public:
  template <typename T>
  void Put(T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out_.append(b, sizeof(T));
  }
  void Str(const std::string& s) {
    Put(static_cast<uint32_t>(s.size()));
    out_ += s;
  }
  void Box(const Box3D& b) {
    for (double v : {b.x, b.y, b.z, b.l, b.w, b.h, b.yaw}) Put(v);
  }
  void Raw(const char* p, size_t n) { out_.append(p, n); }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}

  template <typename T>
  Status Get(T* v, const char* what) {
    if (in_.size() - pos_ < sizeof(T)) return Truncated(what);
    std::memcpy(v, in_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return Status::Ok();
  }
  // A count of elements of at least `min_size` bytes each: refused when the rest cannot hold
  // them, so a corrupt count never makes us allocate.
  Status Count(uint32_t* n, size_t min_size, const char* what) {
    CDKF_RETURN_IF_ERROR(Get(n, what));
    if (static_cast<uint64_t>(*n) * min_size > in_.size() - pos_) {
      return Status::Corruption("frame encoding: " + std::string(what) + " at byte " +
                                std::to_string(pos_ - 4) + " announces " + std::to_string(*n) +
                                " elements, more than the " + std::to_string(in_.size() - pos_) +
                                " remaining bytes hold");
    }
    return Status::Ok();
  }
  Status Str(std::string* s, const char* what) {
    uint32_t n = 0;
    CDKF_RETURN_IF_ERROR(Count(&n, 1, what));
    s->assign(in_.data() + pos_, n);
    pos_ += n;
    return Status::Ok();
  }
  Status Box(Box3D* b, const char* what) {
    for (double* v : {&b->x, &b->y, &b->z, &b->l, &b->w, &b->h, &b->yaw})
      CDKF_RETURN_IF_ERROR(Get(v, what));
    return Status::Ok();
  }
  size_t pos() const { return pos_; }
  size_t remaining() const { return in_.size() - pos_; }
  std::string_view Peek(size_t n) const { return in_.substr(pos_, n); }
  void Skip(size_t n) { pos_ += n; }

 private:
  Status Truncated(const char* what) const {
    return Status::Corruption("frame encoding: truncated at byte " + std::to_string(pos_) +
                              " while reading " + what);
  }
  std::string_view in_;
  size_t pos_ = 0;
};

// Smallest encoded sizes, for Reader::Count.
constexpr size_t kBoxBytes = 7 * 8;
constexpr size_t kDetBytes = kBoxBytes + 8 + 4 + 5 * 8;
constexpr size_t kAgentBytes = 3 * 8 + 4;
constexpr size_t kGtBytes = 4 + 4 + 4 + 4 + 4 + 5 * 8 + kBoxBytes + 8;
constexpr size_t kFrameBytes = 4 + 4 + 8 + 4 + 1 + 4;

}  // namespace

std::string EncodeLegacyFrames(const std::vector<FrameInput>& frames) {
  Writer w;
  w.Raw(kMagic, sizeof(kMagic));
  w.Put(kVersion);
  w.Put(static_cast<uint32_t>(frames.size()));
  for (const FrameInput& f : frames) {
    w.Str(f.sequence);
    w.Put(static_cast<int32_t>(f.frame));
    w.Put(f.timestamp);
    w.Put(static_cast<uint32_t>(f.agents.size()));
    for (const tracker::AgentFrame& a : f.agents) {
      w.Put(a.ego_T_agent.tx);
      w.Put(a.ego_T_agent.tz);
      w.Put(a.ego_T_agent.yaw);
      w.Put(static_cast<uint32_t>(a.detections.size()));
      for (const tracker::Detection& d : a.detections) {
        w.Box(d.box);
        w.Put(d.score);
        w.Put(static_cast<int32_t>(d.type));
        for (double v : {d.alpha, d.x1, d.y1, d.x2, d.y2}) w.Put(v);
      }
    }
    w.Put(static_cast<uint8_t>(f.has_ground_truth ? 1 : 0));
    w.Put(static_cast<uint32_t>(f.ground_truth.size()));
    for (const eval::TrackingObject& g : f.ground_truth) {
      w.Put(static_cast<int32_t>(g.frame));
      w.Put(static_cast<int32_t>(g.track_id));
      w.Str(g.type);
      w.Put(static_cast<int32_t>(g.truncation));
      w.Put(static_cast<int32_t>(g.occlusion));
      for (double v : {g.alpha, g.x1, g.y1, g.x2, g.y2}) w.Put(v);
      w.Box(g.box);
      w.Put(g.score);
    }
  }
  return w.Take();
}

Result<std::vector<FrameInput>> DecodeLegacyFrames(std::string_view bytes) {
  Reader r(bytes);
  if (r.remaining() < sizeof(kMagic) + 1 ||
      r.Peek(sizeof(kMagic)) != std::string_view(kMagic, sizeof(kMagic))) {
    return Status::Corruption("frame encoding: does not start with \"CDKF\"");
  }
  r.Skip(sizeof(kMagic));
  uint8_t version = 0;
  CDKF_RETURN_IF_ERROR(r.Get(&version, "the version"));
  if (version != kVersion) {
    return Status::Corruption("frame encoding: version " + std::to_string(version) +
                              ", this build reads version " + std::to_string(kVersion));
  }
  uint32_t n_frames = 0;
  CDKF_RETURN_IF_ERROR(r.Count(&n_frames, kFrameBytes, "the frame count"));
  std::vector<FrameInput> frames(n_frames);
  for (FrameInput& f : frames) {
    int32_t i32 = 0;
    CDKF_RETURN_IF_ERROR(r.Str(&f.sequence, "a sequence name"));
    CDKF_RETURN_IF_ERROR(r.Get(&i32, "a frame index"));
    f.frame = i32;
    CDKF_RETURN_IF_ERROR(r.Get(&f.timestamp, "a timestamp"));
    uint32_t n_agents = 0;
    CDKF_RETURN_IF_ERROR(r.Count(&n_agents, kAgentBytes, "an agent count"));
    f.agents.resize(n_agents);
    for (tracker::AgentFrame& a : f.agents) {
      CDKF_RETURN_IF_ERROR(r.Get(&a.ego_T_agent.tx, "an ego_T_agent"));
      CDKF_RETURN_IF_ERROR(r.Get(&a.ego_T_agent.tz, "an ego_T_agent"));
      CDKF_RETURN_IF_ERROR(r.Get(&a.ego_T_agent.yaw, "an ego_T_agent"));
      uint32_t n_dets = 0;
      CDKF_RETURN_IF_ERROR(r.Count(&n_dets, kDetBytes, "a detection count"));
      a.detections.resize(n_dets);
      for (tracker::Detection& d : a.detections) {
        CDKF_RETURN_IF_ERROR(r.Box(&d.box, "a detection box"));
        CDKF_RETURN_IF_ERROR(r.Get(&d.score, "a detection score"));
        CDKF_RETURN_IF_ERROR(r.Get(&i32, "a detection type"));
        d.type = i32;
        for (double* v : {&d.alpha, &d.x1, &d.y1, &d.x2, &d.y2})
          CDKF_RETURN_IF_ERROR(r.Get(v, "a detection's 2D fields"));
      }
    }
    uint8_t has_gt = 0;
    CDKF_RETURN_IF_ERROR(r.Get(&has_gt, "has_ground_truth"));
    if (has_gt > 1) {
      return Status::Corruption("frame encoding: has_ground_truth at byte " +
                                std::to_string(r.pos() - 1) + " is " + std::to_string(has_gt) +
                                ", not 0 or 1");
    }
    f.has_ground_truth = has_gt == 1;
    uint32_t n_gt = 0;
    CDKF_RETURN_IF_ERROR(r.Count(&n_gt, kGtBytes, "a ground-truth count"));
    f.ground_truth.resize(n_gt);
    for (eval::TrackingObject& g : f.ground_truth) {
      CDKF_RETURN_IF_ERROR(r.Get(&i32, "a ground-truth frame"));
      g.frame = i32;
      CDKF_RETURN_IF_ERROR(r.Get(&i32, "a ground-truth id"));
      g.track_id = i32;
      CDKF_RETURN_IF_ERROR(r.Str(&g.type, "a ground-truth type"));
      CDKF_RETURN_IF_ERROR(r.Get(&i32, "a truncation"));
      g.truncation = i32;
      CDKF_RETURN_IF_ERROR(r.Get(&i32, "an occlusion"));
      g.occlusion = i32;
      for (double* v : {&g.alpha, &g.x1, &g.y1, &g.x2, &g.y2})
        CDKF_RETURN_IF_ERROR(r.Get(v, "a ground-truth's 2D fields"));
      CDKF_RETURN_IF_ERROR(r.Box(&g.box, "a ground-truth box"));
      CDKF_RETURN_IF_ERROR(r.Get(&g.score, "a ground-truth score"));
    }
  }
  if (r.remaining() != 0) {
    return Status::Corruption("frame encoding: " + std::to_string(r.remaining()) +
                              " trailing bytes after " + std::to_string(n_frames) + " frames");
  }
  return frames;
}

}  // namespace cdkf::storage
