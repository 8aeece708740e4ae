// Fuzz target: the seqmap reader (dataset/kitti_io.h, ReadSeqmap).
// Property: any file gives entries or a Status; each entry read is a plain unique name with a
// non-empty range 0 <= first <= last whose frame count is representable.
#include <climits>
#include <set>

#include "cdkf/dataset/kitti_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cdkf;
  const std::string path = fuzz::WriteScratchFile("seqmap.txt", data, size);
  Result<std::vector<dataset::SeqmapEntry>> entries = dataset::ReadSeqmap(path);
  if (!entries.ok()) {
    CDKF_FUZZ_CHECK(!entries.status().message().empty(), "error without a message");
    return 0;
  }
  std::set<std::string> names;
  for (const dataset::SeqmapEntry& e : *entries) {
    CDKF_FUZZ_CHECK(e.first >= 0 && e.first <= e.last, e.name + ": bad range");
    CDKF_FUZZ_CHECK(static_cast<long long>(e.last) - e.first + 1 <= INT_MAX,
                    e.name + ": num_frames() overflows int");
    CDKF_FUZZ_CHECK(e.num_frames() >= 1, e.name + ": empty range");
    CDKF_FUZZ_CHECK(!e.name.empty() && e.name.find('/') == std::string::npos, "bad name " + e.name);
    CDKF_FUZZ_CHECK(names.insert(e.name).second, "duplicate name " + e.name);
  }
  return 0;
}
