// Text from elsewhere (run names, agent names, a server's messages) as it may be printed to a
// terminal: control characters, DEL and bytes above 0x7e as \xNN, a backslash as \\, so that a
// name cannot clear the screen, move the cursor or forge a line of a table; at most `max_bytes`
// of it, with "..." when cut.
#pragma once

#include <string>
#include <string_view>

namespace cdkf::client {

inline std::string Printable(std::string_view text, size_t max_bytes = 256) {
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

}  // namespace cdkf::client
