#include "iso_time.h"

#include <cctype>
#include <cstdio>
#include <ctime>

namespace cdkf::client {
namespace {

// Reads exactly `n` digits at text[*i] into *out.
bool Digits(const std::string& text, size_t* i, int n, int* out) {
  int v = 0;
  for (int k = 0; k < n; ++k, ++*i) {
    if (*i >= text.size() || !std::isdigit(static_cast<unsigned char>(text[*i]))) return false;
    v = v * 10 + (text[*i] - '0');
  }
  *out = v;
  return true;
}

bool Expect(const std::string& text, size_t* i, char c) {
  if (*i >= text.size() || text[*i] != c) return false;
  ++*i;
  return true;
}

int DaysIn(int year, int month) {
  static const int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  return month == 2 && leap ? 29 : kDays[month - 1];
}

}  // namespace

Result<std::string> ParseIsoTime(const std::string& text) {
  const Status bad = Status::InvalidArgument(
      "'" + text +
      "' is not an ISO-8601 date or date and time (e.g. 2026-12-20, 2026-12-20T14:30, "
      "2026-12-20T14:30:00Z or 2026-12-20T14:30:00+01:00; a time without a zone is UTC)");
  size_t i = 0;
  int year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0, ms = 0;
  if (!Digits(text, &i, 4, &year) || !Expect(text, &i, '-') || !Digits(text, &i, 2, &month) ||
      !Expect(text, &i, '-') || !Digits(text, &i, 2, &day)) {
    return bad;
  }
  if (month < 1 || month > 12 || day < 1 || day > DaysIn(year, month)) {
    return Status::InvalidArgument("'" + text + "': " + text.substr(0, 10) +
                                   " is not a date of the calendar");
  }
  int offset_minutes = 0;
  if (i < text.size()) {
    if (text[i] != 'T' && text[i] != 't' && text[i] != ' ') return bad;
    ++i;
    if (!Digits(text, &i, 2, &hour) || !Expect(text, &i, ':') || !Digits(text, &i, 2, &minute)) {
      return bad;
    }
    if (i < text.size() && text[i] == ':') {
      ++i;
      if (!Digits(text, &i, 2, &second)) return bad;
      if (i < text.size() && text[i] == '.') {
        ++i;
        int scale = 100, digits = 0;
        while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) {
          ms += (text[i] - '0') * scale;
          scale /= 10;
          ++i;
          ++digits;
        }
        if (digits == 0) return bad;
      }
    }
    if (hour > 23 || minute > 59 || second > 59) {
      return Status::InvalidArgument("'" + text + "': not a time of day");
    }
    if (i < text.size()) {
      if (text[i] == 'Z' || text[i] == 'z') {
        ++i;
      } else if (text[i] == '+' || text[i] == '-') {
        const int sign = text[i] == '+' ? 1 : -1;
        ++i;
        int oh = 0, om = 0;
        if (!Digits(text, &i, 2, &oh)) return bad;
        if (i < text.size() && text[i] == ':') ++i;
        if (!Digits(text, &i, 2, &om) || oh > 23 || om > 59) return bad;
        offset_minutes = sign * (oh * 60 + om);
      } else {
        return bad;
      }
    }
    if (i != text.size()) return bad;
  }
  std::tm t{};
  t.tm_year = year - 1900;
  t.tm_mon = month - 1;
  t.tm_mday = day;
  t.tm_hour = hour;
  t.tm_min = minute;
  t.tm_sec = second;
  const time_t utc = timegm(&t) - static_cast<time_t>(offset_minutes) * 60;
  std::tm out{};
  gmtime_r(&utc, &out);
  char buf[96];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", out.tm_year + 1900,
                out.tm_mon + 1, out.tm_mday, out.tm_hour, out.tm_min, out.tm_sec, ms);
  return std::string(buf);
}

}  // namespace cdkf::client
