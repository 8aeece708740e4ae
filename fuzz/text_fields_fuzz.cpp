// Fuzz target: the field helpers every text reader uses (dataset/text_fields.h).
// Input: one byte choosing the delimiter, then a line.
// Properties: Trim leaves no surrounding whitespace; ',' splitting gives one field more than
// there are commas; ' ' splitting gives non-empty fields free of whitespace; ParseDouble accepts
// only finite values and reads the shortest round-trip text of its value back as the same value;
// ParseIntegral accepts exactly the integral doubles in int range that ParseDouble accepts.
#include <algorithm>
#include <charconv>
#include <climits>

#include "cdkf/dataset/text_fields.h"
#include "fuzz_support.h"

namespace {

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace cdkf;
  using dataset::LineRef;
  if (size == 0) return 0;
  const char delimiter = (data[0] & 1) ? ',' : ' ';
  const std::string_view line(reinterpret_cast<const char*>(data) + 1, size - 1);
  const LineRef where{"fuzz.txt", 1};

  const std::string_view trimmed = dataset::Trim(line);
  CDKF_FUZZ_CHECK(trimmed.empty() || (!IsSpace(trimmed.front()) && !IsSpace(trimmed.back())),
                  "Trim left whitespace");

  const std::vector<std::string_view> fields = dataset::SplitFields(line, delimiter);
  if (delimiter == ',') {
    CDKF_FUZZ_CHECK(
        fields.size() == static_cast<size_t>(std::count(line.begin(), line.end(), ',')) + 1,
        "wrong field count");
  }
  for (std::string_view f : fields) {
    if (delimiter == ' ') {
      CDKF_FUZZ_CHECK(!f.empty(), "empty field");
      CDKF_FUZZ_CHECK(f.find_first_of(" \t\r\n\v\f") == std::string_view::npos, "blank in a field");
    }
    CDKF_FUZZ_CHECK(f == dataset::Trim(f), "field not trimmed");

    Result<double> d = dataset::ParseDouble(f, where, "f", 1);
    Result<int> i = dataset::ParseIntegral(f, where, "f", 1);
    if (!d.ok()) {
      CDKF_FUZZ_CHECK(!i.ok(), "integral but not a double: " + std::string(f));
      CDKF_FUZZ_CHECK(d.status().message().find("fuzz.txt:1: field 'f' (1)") == 0,
                      "error does not name the field: " + d.status().message());
      continue;
    }
    CDKF_FUZZ_CHECK(std::isfinite(*d), "non-finite value from " + std::string(f));
    char buf[64];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), *d);
    CDKF_FUZZ_CHECK(ec == std::errc(), "to_chars failed");
    Result<double> back = dataset::ParseDouble(std::string_view(buf, end - buf), where, "f", 1);
    CDKF_FUZZ_CHECK(back.ok() && *back == *d,
                    "shortest text does not read back: " + std::string(buf, end - buf));
    const bool integral = *d == std::trunc(*d) && *d >= INT_MIN && *d <= INT_MAX;
    CDKF_FUZZ_CHECK(i.ok() == integral, "ParseIntegral disagrees on " + std::string(f));
    if (i.ok())
      CDKF_FUZZ_CHECK(static_cast<double>(*i) == *d, "wrong integer from " + std::string(f));
  }
  return 0;
}
