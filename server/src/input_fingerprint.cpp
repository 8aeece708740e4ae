#include "cdkf/server/input_fingerprint.h"

#include <openssl/evp.h>

#include <cmath>
#include <cstdint>
#include <cstring>

#include "cdkf/check.h"

namespace cdkf::server {

namespace {

// One SHA-256 in progress. Move-only; Hex() finishes a copy, so more can be added after it.
class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new()) {
    CDKF_CHECK(ctx_ != nullptr && EVP_DigestInit_ex(ctx_, EVP_sha256(), nullptr) == 1);
  }
  ~Sha256() { EVP_MD_CTX_free(ctx_); }
  Sha256(Sha256&& o) noexcept : ctx_(o.ctx_) { o.ctx_ = nullptr; }
  Sha256& operator=(Sha256&& o) noexcept {
    std::swap(ctx_, o.ctx_);
    return *this;
  }
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void Add(const std::string& bytes) {
    CDKF_CHECK(EVP_DigestUpdate(ctx_, bytes.data(), bytes.size()) == 1);
  }
  std::string Hex() const {
    EVP_MD_CTX* copy = EVP_MD_CTX_new();
    CDKF_CHECK(copy != nullptr && EVP_MD_CTX_copy_ex(copy, ctx_) == 1);
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    CDKF_CHECK(EVP_DigestFinal_ex(copy, digest, &n) == 1);
    EVP_MD_CTX_free(copy);
    static constexpr char kHex[] = "0123456789abcdef";
    std::string hex;
    for (unsigned int i = 0; i < n; ++i) {
      hex += kHex[digest[i] >> 4];
      hex += kHex[digest[i] & 15];
    }
    return hex;
  }

 private:
  EVP_MD_CTX* ctx_;
};

// The canonical encoding: fixed-width little-endian integers, doubles as their bit patterns,
// strings with their length first.
void PutU64(uint64_t v, std::string* out) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void PutI32(int32_t v, std::string* out) {
  const auto u = static_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}
void PutDouble(double v, std::string* out) {
  uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  PutU64(bits, out);
}
void PutString(const std::string& s, std::string* out) {
  PutU64(s.size(), out);
  out->append(s);
}
void PutBox(const Box3D& b, std::string* out) {
  for (const double v : {b.x, b.y, b.z, b.l, b.w, b.h, b.yaw}) PutDouble(v, out);
}

}  // namespace

struct InputFingerprint::Digests {
  Sha256 whole, labels;
  struct Agent {
    Sha256 sha;
    int64_t frames = 0, boxes = 0;
  };
  std::vector<Agent> agents;  // by index: 0 is the ego
  int64_t frames = 0, boxes = 0, labelled_frames = 0, label_boxes = 0;
  struct Range {
    int first = 0, last = 0;
    int64_t frames = 0;
  };
  std::vector<std::pair<std::string, Range>> sequences;  // in the order received
  std::string frame, record;  // scratch of Add: the frame's header, one record (kept allocated)
};

InputFingerprint::InputFingerprint() : d_(std::make_unique<Digests>()) {}
InputFingerprint::~InputFingerprint() = default;
InputFingerprint::InputFingerprint(InputFingerprint&&) noexcept = default;
InputFingerprint& InputFingerprint::operator=(InputFingerprint&&) noexcept = default;

void InputFingerprint::Add(const FrameInput& f) {
  Digests& d = *d_;
  std::string& frame = d.frame;  // what every record of this frame starts with
  frame.clear();
  PutString(f.sequence, &frame);
  PutI32(f.frame, &frame);
  std::string& bytes = d.record;
  bytes = frame;  // the whole input also says how many agents the frame has
  PutU64(f.agents.size(), &bytes);
  d.whole.Add(bytes);
  if (d.agents.size() < f.agents.size()) d.agents.resize(f.agents.size());
  for (size_t a = 0; a < f.agents.size(); ++a) {
    const tracker::AgentFrame& agent = f.agents[a];
    bytes = frame;
    PutU64(a, &bytes);
    for (const double v : {agent.ego_T_agent.tx, agent.ego_T_agent.tz, agent.ego_T_agent.yaw}) {
      PutDouble(v, &bytes);
    }
    PutU64(agent.detections.size(), &bytes);
    for (const tracker::Detection& det : agent.detections) {
      PutBox(det.box, &bytes);
      PutDouble(det.score, &bytes);
      PutI32(det.type, &bytes);
    }
    // A late agent's record ends with its age (an in-time one's bytes are those before ages).
    if (agent.age != 0 || std::signbit(agent.age)) PutDouble(agent.age, &bytes);
    d.whole.Add(bytes);
    d.agents[a].sha.Add(bytes);
    d.agents[a].frames += 1;
    d.agents[a].boxes += static_cast<int64_t>(agent.detections.size());
    d.boxes += static_cast<int64_t>(agent.detections.size());
  }
  d.frames += 1;
  if (f.has_ground_truth) {
    std::string& labels = bytes;
    labels = frame;
    PutU64(f.ground_truth.size(), &labels);
    for (const eval::TrackingObject& g : f.ground_truth) {
      PutI32(g.track_id, &labels);
      PutString(g.type, &labels);
      PutI32(g.truncation, &labels);
      PutI32(g.occlusion, &labels);
      for (const double v : {g.alpha, g.x1, g.y1, g.x2, g.y2}) PutDouble(v, &labels);
      PutBox(g.box, &labels);
    }
    d.labels.Add(labels);
    d.labelled_frames += 1;
    d.label_boxes += static_cast<int64_t>(f.ground_truth.size());
  }
  if (d.sequences.empty() || d.sequences.back().first != f.sequence) {
    d.sequences.push_back({f.sequence, {f.frame, f.frame, 0}});
  }
  Digests::Range& r = d.sequences.back().second;
  r.last = f.frame;
  r.frames += 1;
}

nlohmann::json InputFingerprint::Document() const {
  const Digests& d = *d_;
  nlohmann::json agents = nlohmann::json::array();
  for (size_t a = 0; a < d.agents.size(); ++a) {
    agents.push_back({{"index", a},
                      {"frames", d.agents[a].frames},
                      {"boxes", d.agents[a].boxes},
                      {"sha256", d.agents[a].sha.Hex()}});
  }
  Sha256 sequences;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [name, r] : d.sequences) {
    std::string bytes;
    PutString(name, &bytes);
    PutI32(r.first, &bytes);
    PutI32(r.last, &bytes);
    PutU64(static_cast<uint64_t>(r.frames), &bytes);
    sequences.Add(bytes);
    list.push_back({{"name", name}, {"first", r.first}, {"last", r.last}, {"frames", r.frames}});
  }
  return {{"sha256", d.whole.Hex()},
          {"frames", d.frames},
          {"boxes", d.boxes},
          {"agents", std::move(agents)},
          {"labels",
           {{"frames", d.labelled_frames}, {"boxes", d.label_boxes}, {"sha256", d.labels.Hex()}}},
          {"sequences", {{"sha256", sequences.Hex()}, {"list", std::move(list)}}}};
}

}  // namespace cdkf::server
