#include "cdkf/dataset/text_fields.h"

#include <sys/stat.h>

#include <cerrno>
#include <charconv>
#include <cmath>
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

std::string_view Trim(std::string_view s) {
  const char* ws = " \t\r\n\v\f";
  const size_t b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  const size_t e = s.find_last_not_of(ws);
  return s.substr(b, e - b + 1);
}

namespace {
// Separators of blank-delimited files: the whitespace Trim strips ('\r' and '\n' too, so CRLF
// files split cleanly), so that no field trims to empty.
bool IsBlank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}
}  // namespace

std::vector<std::string_view> SplitFields(std::string_view line, char delimiter) {
  std::vector<std::string_view> out;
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
    return out;
  }
  size_t start = 0;
  while (true) {
    const size_t pos = line.find(delimiter, start);
    out.push_back(Trim(line.substr(start, pos == std::string_view::npos ? pos : pos - start)));
    if (pos == std::string_view::npos) break;
    start = pos + 1;
  }
  return out;
}

namespace {
Status FieldError(const LineRef& where, std::string_view field, int index, std::string_view text,
                  const std::string& what) {
  return Status::InvalidArgument(where.Where() + ": field '" + std::string(field) + "' (" +
                                 std::to_string(index) + "): " + what + ", got '" +
                                 std::string(text) + "'");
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

Result<std::vector<std::string>> ReadLines(const std::string& path, size_t max_bytes) {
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
  std::vector<std::string> lines;
  std::string_view rest = *text;
  while (
      !rest.empty()) {  // as std::getline: a last line without '\n' counts, "" after one does not
    const size_t nl = rest.find('\n');
    lines.emplace_back(rest.substr(0, nl));
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
  }
  return lines;
}

}  // namespace cdkf::dataset
