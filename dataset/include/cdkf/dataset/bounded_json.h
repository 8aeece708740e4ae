// Bounded reading of JSON and text from outside the process: request and reply bodies, config,
// grid and baseline files, documents read back from a database, DDS announcements.
//
// nlohmann::json parses without recursion, but copying, comparing, dumping and every walk of a
// document recurse once per level: a body nested 100,000 deep overflows the stack of whoever
// touches it next. Every parse of outside input therefore goes through ParseJson, which checks
// the nesting depth and the size first (one pass over the bytes, no recursion, no allocation)
// and only then builds the document. The bounds below are far above any document CDKF-Track
// writes (a configuration nests 3 levels, a stored evaluation 7) and far below what any stack
// holds.
//
// Files are read with ReadBoundedFile: a regular file of at most `max_bytes`, never a device, a
// FIFO or a socket (a path that is a symlink to /dev/zero is refused, not read forever).
//
// Thread-safe: plain functions of their arguments.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/status.h"

namespace cdkf::dataset {

// The deepest nesting of arrays and objects any JSON input may have.
inline constexpr int kMaxJsonDepth = 64;
// The largest JSON document read from a file or the database [bytes].
inline constexpr size_t kMaxJsonBytes = size_t{64} << 20;

struct JsonBounds {
  size_t max_bytes = kMaxJsonBytes;  // [bytes]
  int max_depth = kMaxJsonDepth;     // arrays and objects, the outermost counted as 1
};

// OK when `text` is at most max_bytes long and no array or object in it (outside strings) is
// nested deeper than max_depth; else InvalidArgument "<where>: JSON nested deeper than 64
// levels (at byte N)" or "<where>: JSON of N bytes, the limit is M". Says nothing of validity
// otherwise (ParseJson does).
Status CheckJsonBounds(std::string_view text, const std::string& where, JsonBounds bounds = {});

// The document `text`, after CheckJsonBounds: InvalidArgument "<where>: ..." for a bound or
// "<where>: not valid JSON: <the parser's reason>" (a number out of range such as 1e400
// included). Never throws.
Result<nlohmann::json> ParseJson(std::string_view text, const std::string& where,
                                 JsonBounds bounds = {});
Result<nlohmann::ordered_json> ParseOrderedJson(std::string_view text, const std::string& where,
                                                JsonBounds bounds = {});

// A model file's document: a JSON object whose "format" is `format` and whose keys are all in
// `keys` (which need not name "format"). InvalidArgument "<where>: must be a JSON object",
// "<where>: format: must be \"<format>\"" or "<where>: <key>: unknown key".
Result<nlohmann::json> ParseFormatDocument(std::string_view text, const std::string& where,
                                           const std::string& format,
                                           const std::vector<std::string>& keys);

// The document, or a discarded value (is_discarded()) when `text` breaks a bound or is not JSON:
// for callers that name the failure themselves.
nlohmann::json ParseJsonOrDiscarded(std::string_view text, JsonBounds bounds = {});

// The whole content of the regular file `path` (symlinks followed). NotFound "<what> <path>: no
// such file"; InvalidArgument "<what> <path>: is a directory / a character device / a FIFO /
// ..., not a regular file", or "... is N bytes, the limit is M" (checked before reading, and
// again while reading: a file that grows is cut off, not followed); IoError for a read failure.
// `what` names the file's role ("--config", "the grid file"); "" prints the path alone.
Result<std::string> ReadBoundedFile(const std::string& path, size_t max_bytes,
                                    const std::string& what = "");

}  // namespace cdkf::dataset
