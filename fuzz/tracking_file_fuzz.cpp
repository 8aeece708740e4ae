// Fuzz target: the KITTI tracking label and result reader (dataset/kitti_io.h, ReadTrackingFile)
// and the result writer (FormatResultLine, ToResultObject).
// Input: one byte choosing labels (even) or results (odd), then the file.
// Properties: any file gives objects or a Status; every object that is not DontCare has a valid
// box; a result file never repeats (frame, id). Round trip, as kitti_io.h promises: a track made
// from each object read, written with FormatResultLine and read back, equals ToResultObject of
// that track (when the sizes do not print as 0, which the reader rightly refuses).
#include <cstdio>
#include <set>
#include <utility>

#include "cdkf/dataset/kitti_io.h"
#include "fuzz_support.h"

namespace {

using cdkf::eval::TrackingObject;

int TypeId(const std::string& lower) {
  if (lower == "pedestrian") return 1;
  if (lower == "car") return 2;
  if (lower == "cyclist") return 3;
  return 0;
}

double Printed(double v) {
  char buf[512];
  std::snprintf(buf, sizeof(buf), "%f", v);
  return std::strtod(buf, nullptr);
}

std::string Describe(const TrackingObject& o) {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "frame %d id %d type '%s' trunc %d occ %d alpha %.17g 2d %.17g %.17g %.17g %.17g "
                "box %.17g %.17g %.17g %.17g %.17g %.17g %.17g score %.17g",
                o.frame, o.track_id, o.type.c_str(), o.truncation, o.occlusion, o.alpha, o.x1, o.y1,
                o.x2, o.y2, o.box.x, o.box.y, o.box.z, o.box.l, o.box.w, o.box.h, o.box.yaw,
                o.score);
  return buf;
}

bool Same(const TrackingObject& a, const TrackingObject& b) {
  return a.frame == b.frame && a.track_id == b.track_id && a.type == b.type &&
         a.truncation == b.truncation && a.occlusion == b.occlusion && a.alpha == b.alpha &&
         a.x1 == b.x1 && a.y1 == b.y1 && a.x2 == b.x2 && a.y2 == b.y2 && a.box == b.box &&
         a.score == b.score;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cdkf;
  if (size == 0) return 0;
  const auto kind =
      (data[0] & 1) ? dataset::TrackingFileKind::kResults : dataset::TrackingFileKind::kLabels;
  const std::string path = fuzz::WriteScratchFile("tracking.txt", data + 1, size - 1);
  Result<std::vector<TrackingObject>> objects = dataset::ReadTrackingFile(path, kind);
  if (!objects.ok()) {
    CDKF_FUZZ_CHECK(!objects.status().message().empty(), "error without a message");
    return 0;
  }
  std::set<std::pair<int, int>> ids;
  for (const TrackingObject& o : *objects) {
    CDKF_FUZZ_CHECK(o.frame >= 0, Describe(o));
    if (o.type == "dontcare") continue;
    const Box3D& b = o.box;
    CDKF_FUZZ_CHECK(Box3D::Make(b.x, b.y, b.z, b.l, b.w, b.h, b.yaw).ok(), Describe(o));
    if (kind != dataset::TrackingFileKind::kResults) continue;
    if (o.track_id != -1) {
      CDKF_FUZZ_CHECK(ids.insert({o.frame, o.track_id}).second, "repeated id: " + Describe(o));
    }
    if (!(Printed(b.l) > 0 && Printed(b.w) > 0 && Printed(b.h) > 0)) continue;
    tracker::TrackOutput t;
    t.id = o.track_id;
    t.box = b;
    t.info.type = TypeId(o.type);
    t.info.alpha = o.alpha;
    t.info.x1 = o.x1;
    t.info.y1 = o.y1;
    t.info.x2 = o.x2;
    t.info.y2 = o.y2;
    t.info.score = o.score;
    const std::string line = dataset::FormatResultLine(o.frame, t);
    const std::string again_path = fuzz::ScratchDir::Path() + "/again.txt";
    fuzz::WriteFile(again_path, line);
    Result<std::vector<TrackingObject>> again =
        dataset::ReadTrackingFile(again_path, dataset::TrackingFileKind::kResults);
    CDKF_FUZZ_CHECK(again.ok(), again.status().message() + "\n  line: " + line);
    CDKF_FUZZ_CHECK(again->size() == 1, "line read as " + std::to_string(again->size()));
    const TrackingObject expected = dataset::ToResultObject(o.frame, t);
    CDKF_FUZZ_CHECK(Same(again->front(), expected), "round trip differs:\n  read     " +
                                                        Describe(again->front()) + "\n  expected " +
                                                        Describe(expected) + "\n  line: " + line);
  }
  return 0;
}
