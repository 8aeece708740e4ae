// Fuzz target: a whole data-set folder read by the readers of kitti_io.h and summarised
// (dataset/dataset_stats.h, LoadStatsInput and ComputeStats): the path `cdkf stats` takes.
// Input: up to four parts separated by the byte 0x1e (ASCII record separator): seqmap.txt, the
// label file, agent ego's detection file and agent 1's detection file. The label and detection
// parts are written for each of the first kMaxSequences sequences of the seqmap; an agent folder
// exists only when its part is given.
// Properties: any folder gives statistics or a Status; the statistics count what was read
// (frames = sum of the seqmap ranges, fractions in [0, 1]).
#include <filesystem>

#include "cdkf/dataset/dataset_stats.h"
#include "cdkf/dataset/kitti_io.h"
#include "fuzz_support.h"

namespace {

constexpr size_t kMaxSequences = 4;
constexpr char kSeparator = '\x1e';

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cdkf;
  namespace fs = std::filesystem;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::vector<std::string_view> parts;
  for (size_t start = 0;;) {
    const size_t end = input.find(kSeparator, start);
    parts.push_back(input.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos || parts.size() == 4) break;
    start = end + 1;
  }
  const fs::path root = fs::path(fuzz::ScratchDir::Path()) / "dataset";
  std::error_code ec;
  fs::remove_all(root, ec);
  fuzz::WriteFile(root / "seqmap.txt", parts[0]);
  Result<std::vector<dataset::SeqmapEntry>> seqmap =
      dataset::ReadSeqmap((root / "seqmap.txt").string());
  if (seqmap.ok()) {
    const char* agents[2] = {"ego", "1"};
    for (size_t s = 0; s < seqmap->size() && s < kMaxSequences; ++s) {
      const std::string file = (*seqmap)[s].name + ".txt";
      // A name beyond NAME_MAX or with a NUL cannot be written; the reader reports the file.
      if (file.size() > 200 || file.find('\0') != std::string::npos) continue;
      if (parts.size() > 1) fuzz::WriteFile(root / "label" / file, parts[1]);
      for (size_t a = 0; a + 2 < parts.size(); ++a) {
        fuzz::WriteFile(root / "detection" / agents[a] / file, parts[a + 2]);
      }
    }
  }
  Result<dataset::DatasetStats> stats = dataset::ComputeDatasetStats(root.string());
  if (!stats.ok()) {
    CDKF_FUZZ_CHECK(!stats.status().message().empty(), "error without a message");
    return 0;
  }
  CDKF_FUZZ_CHECK(seqmap.ok(), "statistics of a folder whose seqmap does not read");
  int64_t frames = 0;
  for (const dataset::SeqmapEntry& e : *seqmap) frames += e.num_frames();
  CDKF_FUZZ_CHECK(stats->frames == frames, "frames " + std::to_string(stats->frames) +
                                               ", the seqmap has " + std::to_string(frames));
  for (double f : stats->range_histogram) {
    CDKF_FUZZ_CHECK(std::isnan(f) || (f >= 0 && f <= 1), "histogram fraction " + std::to_string(f));
  }
  for (double f : stats->seen_by_count) {
    CDKF_FUZZ_CHECK(std::isnan(f) || (f >= 0 && f <= 1), "seen_by fraction " + std::to_string(f));
  }
  return 0;
}
