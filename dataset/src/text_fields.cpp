#include "cdkf/dataset/text_fields.h"

#include <sys/stat.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "cdkf/dataset/bounded_json.h"

namespace cdkf::dataset {

std::string LineRef::Where() const { return std::string(file) + ":" + std::to_string(line); }

std::optional<Comparison> SplitComparison(std::string_view text) {
  constexpr std::string_view kOperatorChars = "<>=!";
  const size_t at = text.find_first_of(kOperatorChars);
  if (at == std::string_view::npos) return std::nullopt;
  size_t end = at;
  while (end < text.size() && kOperatorChars.find(text[end]) != std::string_view::npos) ++end;
  return Comparison{std::string(Trim(text.substr(0, at))), std::string(text.substr(at, end - at)),
                    std::string(Trim(text.substr(end)))};
}

namespace {
// The whitespace Trim strips, and the separators of blank-delimited files ('\r' and '\n' too, so
// CRLF files split cleanly), so that no field trims to empty.
bool IsBlank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}
}  // namespace

std::string_view Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && IsBlank(s[b])) ++b;
  while (e > b && IsBlank(s[e - 1])) --e;
  return s.substr(b, e - b);
}

std::vector<std::string_view> SplitFields(std::string_view line, char delimiter) {
  std::vector<std::string_view> out;
  SplitFieldsInto(line, delimiter, &out);
  return out;
}

void SplitFieldsInto(std::string_view line, char delimiter, std::vector<std::string_view>* fields) {
  std::vector<std::string_view>& out = *fields;
  out.clear();
  if (delimiter == ' ') {
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && IsBlank(line[i])) ++i;
      if (i >= line.size()) break;
      size_t j = i;
      while (j < line.size() && !IsBlank(line[j])) ++j;
      out.push_back(Trim(line.substr(i, j - i)));
      i = j;
    }
    return;
  }
  size_t start = 0;
  while (true) {
    const size_t pos = line.find(delimiter, start);
    out.push_back(Trim(line.substr(start, pos == std::string_view::npos ? pos : pos - start)));
    if (pos == std::string_view::npos) break;
    start = pos + 1;
  }
}

namespace {
Status FieldError(const LineRef& where, std::string_view field, int index, std::string_view text,
                  const std::string& what) {
  return Status::InvalidArgument(where.Where() + ": field '" + std::string(field) + "' (" +
                                 std::to_string(index) + "): " + what + ", got '" +
                                 std::string(text) + "'");
}
}  // namespace

namespace {
// The common case of a number in a file, "[-]DIGITS[.DIGITS]" with at most 15 significant digits
// in all, read exactly as std::from_chars reads it, without it (Clinger's fast path: the digits as
// an integer m < 10^15 < 2^53 and 10^k for k <= 22 decimals are both exact doubles, so m / 10^k
// is the correctly rounded value). False, touching nothing, for every other text.
bool FastDecimal(const char* p, const char* end, double* out) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                      1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const bool negative = p != end && *p == '-';
  if (negative) ++p;
  uint64_t m = 0;
  int digits = 0;
  const char* const int_begin = p;
  while (p != end && *p >= '0' && *p <= '9') {
    m = m * 10 + static_cast<uint64_t>(*p - '0');
    if (m != 0) ++digits;  // leading zeros are not significant
    ++p;
  }
  if (p == int_begin) return false;
  int decimals = 0;
  if (p != end && *p == '.') {
    ++p;
    const char* const frac_begin = p;
    while (p != end && *p >= '0' && *p <= '9') {
      m = m * 10 + static_cast<uint64_t>(*p - '0');
      if (m != 0) ++digits;
      ++decimals;
      ++p;
    }
    if (p == frac_begin) return false;
  }
  if (p != end || digits > 15 || decimals > 22) return false;
  const double v = static_cast<double>(m) / kPow10[decimals];
  *out = negative ? -v : v;
  return true;
}
}  // namespace

Result<double> ParseDouble(std::string_view text, const LineRef& where, std::string_view field,
                           int index) {
  if (text.empty()) return FieldError(where, field, index, text, "empty value");
  const char* begin = text.data();
  const char* end = begin + text.size();
  if (*begin == '+') {  // from_chars rejects a leading '+'; a second sign is not a number
    ++begin;
    if (begin == end || *begin == '-' || *begin == '+') {
      return FieldError(where, field, index, text, "not a number");
    }
  }
  double value = 0;
  if (FastDecimal(begin, end, &value)) return value;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec == std::errc::result_out_of_range) {
    return FieldError(where, field, index, text, "number out of range");
  }
  if (ec != std::errc() || ptr != end) {
    return FieldError(where, field, index, text, "not a number");
  }
  if (!std::isfinite(value)) return FieldError(where, field, index, text, "not finite");
  return value;
}

Result<int> ParseIntegral(std::string_view text, const LineRef& where, std::string_view field,
                          int index) {
  CDKF_ASSIGN_OR_RETURN(double v, ParseDouble(text, where, field, index));
  if (v != std::trunc(v)) return FieldError(where, field, index, text, "not an integer");
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
    return FieldError(where, field, index, text, "integer out of range");
  }
  return static_cast<int>(v);
}

Result<std::string> ReadText(const std::string& path, size_t max_bytes) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return Status::NotFound(path + ": no such file");
    return Status::IoError(path + ": " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode)) return Status::IoError(path + ": is a directory, expected a file");
  Result<std::string> text = ReadBoundedFile(path, max_bytes);
  if (!text.ok()) {  // not a regular file, too large, or unreadable
    return text.status().code() == Status::Code::kNotFound
               ? text.status()
               : Status::IoError(text.status().message());
  }
  return text;
}

bool NextLine(std::string_view* rest, std::string_view* line) {
  if (rest->empty()) return false;
  const size_t nl = rest->find('\n');
  *line = rest->substr(0, nl);
  *rest = nl == std::string_view::npos ? std::string_view() : rest->substr(nl + 1);
  return true;
}

Result<std::vector<std::string>> ReadLines(const std::string& path, size_t max_bytes) {
  CDKF_ASSIGN_OR_RETURN(const std::string text, ReadText(path, max_bytes));
  std::vector<std::string> lines;
  std::string_view rest = text, line;
  while (NextLine(&rest, &line)) lines.emplace_back(line);
  return lines;
}

}  // namespace cdkf::dataset
