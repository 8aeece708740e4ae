// ISO-8601 dates and times given on the command line (cdkf runs --since), as the UTC time stamps
// the stores write ("2026-12-20T14:30:00.000Z", storage::RunRow::created), so that comparing the
// two strings compares the times.
#pragma once

#include <string>

#include "cdkf/status.h"

namespace cdkf::client {

// "YYYY-MM-DD", or a date with a time "THH:MM[:SS[.fff]]" (a space for the T too) and an optional
// zone "Z", "+HH:MM", "-HH:MM" or "+HHMM"; a time without a zone is UTC. Returns the instant in
// UTC as "YYYY-MM-DDTHH:MM:SS.mmmZ" (a date alone: its midnight). InvalidArgument naming the text
// and the accepted forms for anything else, and for dates that do not exist (2026-02-30).
Result<std::string> ParseIsoTime(const std::string& text);

}  // namespace cdkf::client
