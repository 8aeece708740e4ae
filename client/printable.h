// Text from elsewhere (run names, agent names, a server's messages) as it may be printed to a
// terminal: control characters, DEL and bytes above 0x7e as \xNN, a backslash as \\, so that a
// name cannot clear the screen, move the cursor or forge a line of a table; at most `max_bytes`
// of it, with "..." when cut.
#pragma once

#include <string>
#include <string_view>

#include "cdkf/printable.h"

namespace cdkf::client {

inline std::string Printable(std::string_view text, size_t max_bytes = 256) {
  return EscapedText(text, max_bytes);
}

}  // namespace cdkf::client
