// Fuzz target: the AB3DMOT detection reader and the grouping by frame (dataset/kitti_io.h,
// ReadDetections and GroupByFrame).
// Property: any file gives rows or a Status; every row read has a frame >= 0, a known class and
// a box that Box3D::Make accepts; grouping the rows over their own frame range puts each row in
// its frame, in file order.
#include <algorithm>

#include "cdkf/dataset/kitti_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cdkf;
  const std::string path = fuzz::WriteScratchFile("detections.txt", data, size);
  Result<std::vector<dataset::DetectionRow>> rows = dataset::ReadDetections(path);
  if (!rows.ok()) {
    CDKF_FUZZ_CHECK(!rows.status().message().empty(), "error without a message");
    return 0;
  }
  int first = 0, last = 0;
  for (size_t i = 0; i < rows->size(); ++i) {
    const dataset::DetectionRow& r = (*rows)[i];
    const Box3D& b = r.detection.box;
    CDKF_FUZZ_CHECK(r.frame >= 0, "negative frame");
    CDKF_FUZZ_CHECK(!dataset::TypeName(r.detection.type).empty(), "unknown class");
    CDKF_FUZZ_CHECK(Box3D::Make(b.x, b.y, b.z, b.l, b.w, b.h, b.yaw).ok(), "invalid box");
    CDKF_FUZZ_CHECK(std::isfinite(r.detection.score) && std::isfinite(r.detection.alpha) &&
                        std::isfinite(r.detection.x1) && std::isfinite(r.detection.y2),
                    "non-finite value");
    first = i == 0 ? r.frame : std::min(first, r.frame);
    last = i == 0 ? r.frame : std::max(last, r.frame);
  }
  // Group only small ranges: a range is one vector per frame.
  if (rows->empty() || last - first > 100000) return 0;
  auto frames = dataset::GroupByFrame(*rows, first, last, path);
  CDKF_FUZZ_CHECK(frames.ok(), frames.status().message());
  CDKF_FUZZ_CHECK(frames->size() == static_cast<size_t>(last - first + 1), "wrong frame count");
  std::vector<size_t> next(frames->size(), 0);
  for (const dataset::DetectionRow& r : *rows) {
    const auto& in_frame = (*frames)[r.frame - first];
    size_t& k = next[r.frame - first];
    CDKF_FUZZ_CHECK(k < in_frame.size() && in_frame[k].box == r.detection.box,
                    "row not in its frame in file order");
    ++k;
  }
  // Rows outside a range are an error, never dropped.
  if (last > first) {
    CDKF_FUZZ_CHECK(!dataset::GroupByFrame(*rows, first + 1, last, path).ok(),
                    "a row before the range was accepted");
  }
  return 0;
}
