// Rows for the run-store tests (run_store_test.cpp, run_store_contract_test.cpp): a run's info,
// frames with tracks whose values test the stored precision (1/3 and -pi: 6 decimals; 1e300 and
// -1.25e-7, which prints "-0.000000": their bit patterns), and input frames whose values test
// exact round trips.
#pragma once

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/storage/input_codec.h"
#include "cdkf/storage/run_store.h"
#include "cdkf/storage/track_codec.h"

namespace cdkf::storage {

inline RunInfo SampleInfo(const std::string& name = "v2v4real-cdkf",
                          const std::string& preset = "cdkf") {
  RunInfo info;
  info.name = name;
  info.preset = preset;
  info.config_json = R"({"preset":"cdkf","tracker":{"max_age":2}})";
  info.dataset = "v2v4real/test";
  info.protocol = "bev";
  info.software_version = "0.1.0+test";
  info.iou = 0.7;
  return info;
}

inline TrackRow Track(const std::string& seq, int frame, int id) {
  TrackRow t;
  t.sequence = seq;
  t.frame = frame;
  t.track_id = id;
  t.box = Box3D{1.0 / 3.0 + id, -1.25e-7, 1e300, 4.2, 1.8, 1.5, -3.141592653589793};
  t.score = 0.1 * id;
  return t;
}

inline FrameRow Frame(const std::string& seq, int frame, int n_tracks, bool with_gt = true) {
  FrameRow f;
  f.sequence = seq;
  f.frame = frame;
  f.detections = 3 * n_tracks + 1;
  f.fused = 2 * n_tracks;
  f.tracks = n_tracks;
  if (with_gt) {
    f.tp = n_tracks;
    f.fp = 1;
    f.fn = 2;
    f.ids = 0;
  }
  f.processing_ms = 0.125 + frame;
  for (int i = 0; i < n_tracks; ++i) f.track_rows.push_back(Track(seq, frame, i + 1));
  return f;
}

inline FrameRow WithoutTracks(FrameRow f) {
  f.track_rows.clear();
  return f;
}

// The rows as the store gives them back (track_codec.h).
inline std::vector<TrackRow> Stored(std::vector<TrackRow> rows) {
  for (TrackRow& t : rows) t = StoredTrack(t);
  return rows;
}

// `n` input frames of `seq` from frame `first`: an ego and a second agent with detections, and
// labels; `salt` changes every value. Values of every kind the encoding distinguishes: short
// decimals, a third, -0, 1e300, the smallest subnormal, an infinity, a NaN's bit pattern.
inline std::vector<FrameInput> Input(const std::string& seq, int first, int n, int salt = 0) {
  std::vector<FrameInput> frames;
  for (int k = 0; k < n; ++k) {
    FrameInput f;
    f.sequence = seq;
    f.frame = first + k;
    f.timestamp = 0.1 * (first + k) + salt;
    for (int a = 0; a < 2; ++a) {
      tracker::AgentFrame agent;
      agent.ego_T_agent = {a == 0 ? 0.0 : 12.5 + salt, a == 0 ? -0.0 : 1.0 / 3.0, 0.25 * a};
      for (int d = 0; d < 3 + a; ++d) {
        tracker::Detection det;
        det.box =
            Box3D{-20.691526 + d + salt, -1.1836913, 1.0 / 3.0 + k, 4.295991, 1.9572484, 1.7276131,
                  0.048317425 * d};
        det.score = 0.552363;
        det.type = d == 2 ? 1 : 2;
        det.alpha = d == 1 ? -10.0 : 0.0;
        det.x1 = d == 0 ? 1e300 : 0.0;
        det.y1 = d == 0 ? std::numeric_limits<double>::denorm_min() : -0.0;
        det.x2 = d == 0 ? std::numeric_limits<double>::infinity() : 0.0;
        det.y2 = d == 0 ? std::numeric_limits<double>::quiet_NaN() : 375.5;
        agent.detections.push_back(det);
      }
      f.agents.push_back(agent);
    }
    f.has_ground_truth = k % 3 != 2;
    if (f.has_ground_truth) {
      for (int g = 0; g < 2; ++g) {
        eval::TrackingObject o;
        o.frame = f.frame;
        o.track_id = 100 + g + salt;
        o.type = g == 0 ? "car" : "dontcare";
        o.truncation = g;
        o.occlusion = 2 * g;
        o.box = Box3D{-20.500578 + k, -0.978255, -0.10612263, 3.9799347,
                      2.0622315,      1.6980522, 0.026179945};
        o.score = -1;
        f.ground_truth.push_back(o);
      }
    }
    frames.push_back(f);
  }
  return frames;
}

// `n` input frames of `seq` from `first` of about `bytes` stored bytes in all, one agent whose
// detections are pseudo-random doubles (`seed`): nothing to share with another batch, little to
// compress. For the tests that fill a file.
inline std::vector<FrameInput> BulkyInput(const std::string& seq, int first, int n, size_t bytes,
                                          int seed) {
  uint64_t state = 0x9e3779b97f4a7c15ull * static_cast<uint64_t>(seed + 1);
  auto next = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / 9007199254740992.0 - 0.5;
  };
  // About 14 values of 9 bytes a detection.
  const size_t per_frame = std::max<size_t>(1, bytes / 126 / static_cast<size_t>(n));
  std::vector<FrameInput> frames;
  for (int k = 0; k < n; ++k) {
    FrameInput f;
    f.sequence = seq;
    f.frame = first + k;
    tracker::AgentFrame agent;
    for (size_t d = 0; d < per_frame; ++d) {
      tracker::Detection det;
      det.box = Box3D{next(), next(), next(), next(), next(), next(), next()};
      det.score = next();
      det.alpha = next();
      det.x1 = next();
      det.y1 = next();
      det.x2 = next();
      det.y2 = next();
      agent.detections.push_back(det);
    }
    f.agents.push_back(agent);
    frames.push_back(f);
  }
  return frames;
}

// `bytes` as lower-case hex digits: a blob literal for SQL (SQLite X'..', PostgreSQL decode).
inline std::string Hex(std::string_view bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex;
  for (const char c : bytes) {
    hex += kDigits[static_cast<unsigned char>(c) >> 4];
    hex += kDigits[static_cast<unsigned char>(c) & 15];
  }
  return hex;
}

// Bit for bit the same frames: compared through the fixed-width legacy encoding, which writes
// every double's bit pattern.
inline bool SameFrames(const std::vector<FrameInput>& a, const std::vector<FrameInput>& b) {
  if (EncodeLegacyFrames(a) != EncodeLegacyFrames(b)) return false;
  // The legacy encoding has no ages: every agent's, bit for bit.
  for (size_t f = 0; f < a.size(); ++f) {
    for (size_t k = 0; k < a[f].agents.size(); ++k) {
      if (std::bit_cast<uint64_t>(a[f].agents[k].age) !=
          std::bit_cast<uint64_t>(b[f].agents[k].age)) {
        return false;
      }
    }
  }
  return true;
}

}  // namespace cdkf::storage
