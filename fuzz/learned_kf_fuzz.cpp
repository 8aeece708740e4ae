// Fuzz target: the learned filter's weights reader (dataset/learned_kf_io.h, ParseLearnedKf).
// Properties: any bytes give weights or a Status; weights read have the shapes of
// learned_kf.h and finite values; the format is canonical, so writing them back gives the input
// bytes exactly.
#include <iterator>

#include "cdkf/dataset/learned_kf_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cdkf;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  Result<filter::LearnedKfWeights> w = dataset::ParseLearnedKf(bytes, "fuzz.bin");
  if (!w.ok()) {
    CDKF_FUZZ_CHECK(w.status().message().find("fuzz.bin: ") == 0,
                    "error does not name the source: " + w.status().message());
    return 0;
  }
  CDKF_FUZZ_CHECK(w->ShapesValid(), "weights read with wrong shapes");
  const std::string path = fuzz::ScratchDir::Path() + "/written.bin";
  const Status written = dataset::WriteLearnedKf(path, *w);
  CDKF_FUZZ_CHECK(written.ok(), written.message());
  std::ifstream in(path, std::ios::binary);
  const std::string again((std::istreambuf_iterator<char>(in)), {});
  CDKF_FUZZ_CHECK(again == bytes, "written file differs from the input");
  return 0;
}
