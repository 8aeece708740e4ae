// Text from outside the process (run names, announced hosts, names read from a file) as it may
// be printed to a terminal or a log: control characters, DEL and bytes above 0x7e as \xNN and a
// backslash as \\, so that the text cannot clear the screen, ring the bell, move the cursor or
// forge a line; at most `max_bytes` of it, with "..." when cut. A pure function.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <string_view>

namespace cdkf {

inline std::string EscapedText(std::string_view text,
                               size_t max_bytes = std::numeric_limits<size_t>::max()) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < text.size() && i < max_bytes; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\\') {
      out += "\\\\";
    } else if (c < 0x20 || c >= 0x7f) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (text.size() > max_bytes) out += "...";
  return out;
}

}  // namespace cdkf
