#include "cdkf/storage/track_codec.h"

#include <algorithm>
#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <unordered_map>

#include "cdkf/check.h"
#include "compact_bytes.h"

namespace cdkf::storage {

namespace {

using internal::ByteReader;
using internal::ByteWriter;

constexpr uint64_t kBlockVersion = 1;
constexpr int kFields = 8;        // x, y, z, l, w, h, yaw, score
constexpr double kLargest = 1e7;  // values at least this large keep their bit pattern
// The most bytes a block inflates to: far above a batch of the server's largest limits.
constexpr size_t kMaxInflatedBytes = size_t{256} << 20;
constexpr size_t kTrackMinBytes = 2 + kFields;  // id and type, a byte per value

std::array<double*, kFields> Fields(TrackRow& t) {
  return {&t.box.x, &t.box.y, &t.box.z, &t.box.l, &t.box.w, &t.box.h, &t.box.yaw, &t.score};
}
std::array<double, kFields> Values(const TrackRow& t) {
  return {t.box.x, t.box.y, t.box.z, t.box.l, t.box.w, t.box.h, t.box.yaw, t.score};
}

// v in millionths, as "%.6f" prints it; none when 6 decimals cannot give v's printed text back.
std::optional<int64_t> Millionths(double v) {
  if (!std::isfinite(v) || !(std::fabs(v) < kLargest)) return std::nullopt;
  const double s = v * 1e6;  // within 0.002 of the exact product below 1e7
  double m = std::nearbyint(s);
  if (std::fabs(std::fabs(s - std::trunc(s)) - 0.5) < 0.01) {
    // Near a tie the rounded product may round the other way: the digits printf prints decide.
    char buf[64];
    const std::to_chars_result r =
        std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed, 6);
    int64_t digits = 0;
    bool negative = false;
    for (const char* p = buf; p < r.ptr; ++p) {
      if (*p == '-') {
        negative = true;
      } else if (*p != '.') {
        digits = digits * 10 + (*p - '0');
      }
    }
    m = static_cast<double>(negative ? -digits : digits);
  }
  if (m == 0 && std::signbit(v)) return std::nullopt;  // prints "-0.000000"
  return static_cast<int64_t>(m);
}

double FromMillionths(int64_t q) { return static_cast<double>(q) / 1e6; }

}  // namespace

double StoredTrackValue(double v) {
  const std::optional<int64_t> q = Millionths(v);
  return q ? FromMillionths(*q) : v;
}

TrackRow StoredTrack(TrackRow t) {
  for (double* v : Fields(t)) *v = StoredTrackValue(*v);
  return t;
}

std::string EncodeTrackBlock(const std::vector<const TrackRow*>& tracks) {
  // Frames: runs of equal frame numbers.
  std::vector<std::pair<int, size_t>> frames;  // frame, tracks
  for (const TrackRow* t : tracks) {
    CDKF_CHECK(t->sequence == tracks.front()->sequence);
    if (frames.empty() || frames.back().first != t->frame) {
      CDKF_CHECK(frames.empty() || frames.back().first < t->frame);
      frames.emplace_back(t->frame, 0);
    }
    ++frames.back().second;
  }
  ByteWriter w;
  w.Varint(kBlockVersion);
  w.Varint(frames.size());
  int64_t previous_frame = 0;
  for (const auto& [frame, n] : frames) {
    w.Signed(frame - previous_frame);
    w.Varint(n);
    previous_frame = frame;
  }
  {
    size_t k = 0;
    for (const auto& [frame, n] : frames) {
      int64_t previous_id = 0;
      for (size_t i = 0; i < n; ++i, ++k) {
        w.Signed(tracks[k]->track_id - previous_id);
        w.Signed(tracks[k]->type);
        previous_id = tracks[k]->track_id;
      }
    }
  }
  for (int f = 0; f < kFields; ++f) {
    std::unordered_map<int, int64_t> last;  // track id -> its q of this field, if it had one
    for (const TrackRow* t : tracks) {
      const double v = Values(*t)[static_cast<size_t>(f)];
      const std::optional<int64_t> q = Millionths(v);
      if (!q) {
        w.Varint(1);
        w.Fixed64(std::bit_cast<uint64_t>(v));
        last.erase(t->track_id);
        continue;
      }
      const auto it = last.find(t->track_id);
      const int64_t d = *q - (it == last.end() ? 0 : it->second);
      w.Varint(((static_cast<uint64_t>(d) << 1) ^ static_cast<uint64_t>(d >> 63)) << 1);
      last[t->track_id] = *q;
    }
  }
  return internal::Deflate(w.bytes());
}

std::vector<TrackBlock> EncodeTrackBlocks(const std::vector<const TrackRow*>& rows) {
  std::vector<std::vector<const TrackRow*>> by_sequence;
  std::map<std::string_view, size_t> index;
  for (const TrackRow* t : rows) {
    const auto [it, added] = index.emplace(t->sequence, by_sequence.size());
    if (added) by_sequence.emplace_back();
    by_sequence[it->second].push_back(t);
  }
  std::vector<TrackBlock> blocks;
  blocks.reserve(by_sequence.size());
  for (std::vector<const TrackRow*>& seq : by_sequence) {
    // Stable: a frame's rows keep their output order.
    std::stable_sort(seq.begin(), seq.end(),
                     [](const TrackRow* a, const TrackRow* b) { return a->frame < b->frame; });
    TrackBlock b;
    b.sequence = seq.front()->sequence;
    b.first_frame = seq.front()->frame;
    b.last_frame = seq.back()->frame;
    b.tracks = static_cast<int64_t>(seq.size());
    b.data = EncodeTrackBlock(seq);
    blocks.push_back(std::move(b));
  }
  return blocks;
}

std::vector<TrackBlock> EncodeTrackBlocks(const std::vector<FrameRow>& frames) {
  std::vector<const TrackRow*> rows;
  for (const FrameRow& f : frames)
    for (const TrackRow& t : f.track_rows) rows.push_back(&t);
  return EncodeTrackBlocks(rows);
}

Result<std::vector<TrackRow>> DecodeTrackBlock(std::string_view block, const std::string& sequence,
                                               const std::string& what) {
  CDKF_ASSIGN_OR_RETURN(std::string raw, internal::Inflate(block, kMaxInflatedBytes, what));
  ByteReader r(raw, what);
  uint64_t version = 0;
  CDKF_RETURN_IF_ERROR(r.Varint(&version, "the version"));
  if (version != kBlockVersion) {
    return r.Corrupt("track block version " + std::to_string(version) +
                     ", this build reads version " + std::to_string(kBlockVersion));
  }
  size_t n_frames = 0;
  CDKF_RETURN_IF_ERROR(r.Count(&n_frames, 2, "the frame count"));
  std::vector<TrackRow> tracks;
  int64_t frame = 0;
  for (size_t i = 0; i < n_frames; ++i) {
    int64_t delta = 0;
    CDKF_RETURN_IF_ERROR(r.Signed(&delta, "a frame"));
    frame = static_cast<int64_t>(static_cast<uint64_t>(frame) + static_cast<uint64_t>(delta));
    if (frame < 0 || frame > INT32_MAX) return r.Corrupt("frame " + std::to_string(frame));
    size_t n = 0;
    CDKF_RETURN_IF_ERROR(r.Count(&n, kTrackMinBytes, "a frame's track count"));
    if (tracks.size() + n > (raw.size() - r.pos()) / kTrackMinBytes) {
      return r.Corrupt("the frames announce more tracks than the bytes hold");
    }
    for (size_t k = 0; k < n; ++k) {
      TrackRow t;
      t.sequence = sequence;
      t.frame = static_cast<int>(frame);
      tracks.push_back(std::move(t));
    }
  }
  {
    size_t k = 0;
    while (k < tracks.size()) {
      const int frame_of = tracks[k].frame;
      int64_t id = 0;
      for (; k < tracks.size() && tracks[k].frame == frame_of; ++k) {
        int64_t delta = 0;
        CDKF_RETURN_IF_ERROR(r.Signed(&delta, "a track id"));
        id = static_cast<int64_t>(static_cast<uint64_t>(id) + static_cast<uint64_t>(delta));
        if (id < INT32_MIN || id > INT32_MAX) return r.Corrupt("track id " + std::to_string(id));
        tracks[k].track_id = static_cast<int>(id);
        CDKF_RETURN_IF_ERROR(r.Int(&tracks[k].type, INT32_MIN, INT32_MAX, "a track type"));
      }
    }
  }
  for (int f = 0; f < kFields; ++f) {
    std::unordered_map<int, int64_t> last;
    for (TrackRow& t : tracks) {
      double* v = Fields(t)[static_cast<size_t>(f)];
      uint64_t u = 0;
      CDKF_RETURN_IF_ERROR(r.Varint(&u, "a track value"));
      if ((u & 1) != 0) {
        if (u != 1) return r.Corrupt("a track value has the unknown tag " + std::to_string(u));
        uint64_t bits = 0;
        CDKF_RETURN_IF_ERROR(r.Fixed64(&bits, "a track value"));
        *v = std::bit_cast<double>(bits);
        last.erase(t.track_id);
        continue;
      }
      const uint64_t z = u >> 1;
      const int64_t d = static_cast<int64_t>(z >> 1) ^ -static_cast<int64_t>(z & 1);
      const auto it = last.find(t.track_id);
      // In unsigned arithmetic: corrupt bytes may not overflow a signed sum.
      const auto q = static_cast<int64_t>(static_cast<uint64_t>(d) +
                                          static_cast<uint64_t>(it == last.end() ? 0 : it->second));
      if (q <= -10'000'000'000'000 || q >= 10'000'000'000'000) {
        return r.Corrupt("a track value of " + std::to_string(q) + " millionths");
      }
      *v = FromMillionths(q);
      last[t.track_id] = q;
    }
  }
  CDKF_RETURN_IF_ERROR(r.ExpectEnd());
  return tracks;
}

void AppendTracks(std::vector<TrackRow> block, std::optional<int> frame,
                  std::vector<TrackRow>* out) {
  for (TrackRow& t : block) {
    if (!frame || t.frame == *frame) out->push_back(std::move(t));
  }
}

void SortTracksByFrame(std::vector<TrackRow>* tracks) {
  std::stable_sort(tracks->begin(), tracks->end(),
                   [](const TrackRow& a, const TrackRow& b) { return a.frame < b.frame; });
}

}  // namespace cdkf::storage
