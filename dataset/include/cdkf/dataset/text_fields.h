// Helpers for parsing one line of a delimited text file into named numeric fields, producing
// errors that name the file, the line number and the field.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/status.h"

namespace cdkf::dataset {

// Where a line came from, for error messages: "<file>:<line>".
struct LineRef {
  std::string_view file;
  int line = 0;
  std::string Where() const;
};

// Splits on `delimiter`, or on runs of whitespace (blanks, tabs, \r, \n, \v, \f) when
// delimiter == ' '. Fields are trimmed; blank-separated fields are never empty.
std::vector<std::string_view> SplitFields(std::string_view line, char delimiter);
// The same into *out (cleared first), so that a parser reuses one vector for every line.
void SplitFieldsInto(std::string_view line, char delimiter, std::vector<std::string_view>* out);

// Strips trailing '\r' and surrounding whitespace.
std::string_view Trim(std::string_view s);

// A comparison "LEFT OP RIGHT" (cdkf gate --require, cdkf runs --where), split at the first run
// of the characters < > = !: LEFT and RIGHT trimmed, OP that run as written (each caller checks
// which operators it takes). nullopt when the text has none of those characters.
struct Comparison {
  std::string left, op, right;
};
std::optional<Comparison> SplitComparison(std::string_view text);

// Parses a finite double. Errors name the field: "<file>:<line>: field 'x' (7): ...".
Result<double> ParseDouble(std::string_view text, const LineRef& where, std::string_view field,
                           int index);
// Parses an integer written as an integer or as an integral float ("3", "3.0", "3e0").
Result<int> ParseIntegral(std::string_view text, const LineRef& where, std::string_view field,
                          int index);

// The largest text file ReadLines reads [bytes]: far above any detection, label or seqmap file
// of KITTI or V2V4Real (the largest V2V4Real file is under 1 MB).
inline constexpr size_t kMaxTextFileBytes = size_t{512} << 20;

// Reads a whole text file into lines. A missing file is NotFound; a path that is not a regular
// file (a directory, a device such as /dev/zero, a FIFO), a file over `max_bytes` and other
// failures are IoError naming the path and why.
Result<std::vector<std::string>> ReadLines(const std::string& path,
                                           size_t max_bytes = kMaxTextFileBytes);
// The same file as one text, with the same errors (for parsers that walk it with NextLine rather
// than allocate a string per line).
Result<std::string> ReadText(const std::string& path, size_t max_bytes = kMaxTextFileBytes);
// Takes the next line (without its '\n') off the front of *rest into *line; false when *rest is
// empty. Lines as std::getline and ReadLines have them: a last line without '\n' counts, the ""
// after a final '\n' does not.
bool NextLine(std::string_view* rest, std::string_view* line);

}  // namespace cdkf::dataset
