// Rows for the run-store tests (run_store_test.cpp, run_store_contract_test.cpp): a run's info,
// and frames with tracks whose values test exact round trips (1/3, 1e300, -1.25e-7, -pi).
#pragma once

#include <string>

#include "cdkf/storage/run_store.h"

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

}  // namespace cdkf::storage
