// Fuzz target: the configuration loader (dataset/config.h, ParseConfig) on arbitrary text.
// Properties: any text gives parameters or a Status naming the source (never an exception);
// parameters read print (ConfigToJson) to a document that reads back to the same parameters,
// so printing that again gives the same text.
#include "cdkf/dataset/config.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cdkf;
  const std::string text(reinterpret_cast<const char*>(data), size);
  Result<tracker::CdkfParams> params = dataset::ParseConfig(text, "fuzz.json");
  if (!params.ok()) {
    CDKF_FUZZ_CHECK(params.status().code() == Status::Code::kInvalidArgument,
                    params.status().message());
    CDKF_FUZZ_CHECK(params.status().message().find("fuzz.json") != std::string::npos ||
                        params.status().message().find("preset") != std::string::npos,
                    "error does not name the source: " + params.status().message());
    return 0;
  }
  const std::string printed = dataset::ConfigToJson(*params);
  Result<tracker::CdkfParams> again = dataset::ParseConfig(printed, "printed.json");
  CDKF_FUZZ_CHECK(again.ok(), again.status().message() + "\n" + printed);
  const std::string printed_again = dataset::ConfigToJson(*again);
  CDKF_FUZZ_CHECK(printed_again == printed,
                  "ConfigToJson does not read back:\n" + printed + "---\n" + printed_again);
  return 0;
}
