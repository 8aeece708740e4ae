#include "cdkf/dataset/kitti_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <string_view>
#include <utility>

#include "cdkf/dataset/text_fields.h"

namespace cdkf::dataset {

namespace {

// GCC and Clang's 128-bit integer (not ISO C++; __extension__ keeps -Wpedantic quiet about it).
__extension__ typedef unsigned __int128 Uint128;

// What "%f" prints of v, as an integer: q = |v| x 10^6 rounded half to even, computed exactly in
// 128-bit integers (printf rounds the exact binary value so). For |v| < 2^53 / 10^6 (about 9e9 m
// or rad; every real box) returns true and sets *q; false for larger or not finite values.
bool PrintedMicros(double v, uint64_t* q) {
  constexpr double kLimit = 9007199254740992.0 / 1e6;  // 2^53 / 10^6
  const double a = std::abs(v);
  if (!(a < kLimit)) return false;  // also NaN
  // a = m x 2^e exactly, from the bits (a is finite and not negative here).
  const uint64_t bits = std::bit_cast<uint64_t>(a);
  const int biased = static_cast<int>(bits >> 52);
  const uint64_t fraction = bits & ((uint64_t{1} << 52) - 1);
  const Uint128 m = biased == 0 ? fraction : fraction | (uint64_t{1} << 52);  // m < 2^53
  const int e = biased == 0 ? -1074 : biased - 1075;
  const int shift = -e;  // a x 10^6 = m x 10^6 / 2^shift
  const Uint128 scaled = m * 1000000u;
  Uint128 r = 0;
  if (m == 0) {
    r = 0;
  } else if (shift <= 0) {
    r = scaled << -shift;
  } else if (shift < 120) {
    r = scaled >> shift;
    const Uint128 rest = scaled - (r << shift);
    const Uint128 half = static_cast<Uint128>(1) << (shift - 1);
    if (rest > half || (rest == half && (r & 1) != 0)) ++r;
  }  // else a x 10^6 < 2^-40: prints as 0.000000
  *q = static_cast<uint64_t>(r);
  return true;
}

// The largest frame number of any file. The evaluation and the statistics allocate per frame
// number, so "2000000000" in a file must be an error, not an allocation of gigabytes (or an int
// overflow at LAST + 1). KITTI's longest sequence has 1,059 frames.
constexpr int kMaxFrame = 999999;

Status FrameRangeError(const LineRef& where, std::string_view field, int index, int frame) {
  return Status::InvalidArgument(where.Where() + ": field '" + std::string(field) + "' (" +
                                 std::to_string(index) + "): frame " + std::to_string(frame) +
                                 " is beyond the largest frame number " +
                                 std::to_string(kMaxFrame));
}

bool SkipLine(std::string_view line) {
  const std::string_view t = Trim(line);
  return t.empty() || t.front() == '#';
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

Status CountError(const LineRef& where, size_t got, const std::string& expected) {
  return Status::InvalidArgument(where.Where() + ": expected " + expected + ", got " +
                                 std::to_string(got) + " fields");
}

// Builds a validated box; the error names the file field that is wrong.
Result<Box3D> MakeBox(double x, double y, double z, double l, double w, double h, double ry,
                      const LineRef& where, const int index_of[7]) {
  Result<Box3D> box = Box3D::Make(x, y, z, l, w, h, ry);
  if (box.ok()) return box;
  // Map the box field in the message back to the file's column.
  static const char* kNames[7] = {"x", "y", "z", "l", "w", "h", "yaw"};
  const std::string& msg = box.status().message();
  for (int i = 0; i < 7; ++i) {
    if (msg.find(std::string("'") + kNames[i] + "'") != std::string::npos) {
      const char* file_name = i == 6 ? "ry" : kNames[i];
      return Status::InvalidArgument(where.Where() + ": field '" + file_name + "' (" +
                                     std::to_string(index_of[i]) + "): " + msg);
    }
  }
  return Status::InvalidArgument(where.Where() + ": " + msg);
}

// The frame number of a detection or tracking line: the first field, a non-negative integer.
Result<int> ParseFrame(std::string_view text, const LineRef& where) {
  Result<int> frame = ParseIntegral(text, where, "frame", 1);
  if (frame.ok() && *frame < 0) {
    return Status::InvalidArgument(where.Where() + ": field 'frame' (1): negative frame " +
                                   std::string(text));
  }
  if (frame.ok() && *frame > kMaxFrame) return FrameRangeError(where, "frame", 1, *frame);
  return frame;
}

}  // namespace

Result<std::vector<SeqmapEntry>> ReadSeqmap(const std::string& path) {
  CDKF_ASSIGN_OR_RETURN(const std::vector<std::string> lines, ReadLines(path));
  return ParseSeqmap(lines, path);
}

Result<std::vector<SeqmapEntry>> ParseSeqmap(const std::vector<std::string>& lines,
                                             const std::string& path) {
  std::vector<SeqmapEntry> out;
  std::map<std::string, int> seen;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    if (SkipLine(line)) continue;
    const LineRef where{path, static_cast<int>(i + 1)};
    const auto f = SplitFields(line, ' ');
    if (f.size() != 4) return CountError(where, f.size(), "4 fields 'SSSS empty FIRST LAST'");
    SeqmapEntry e;
    e.name = std::string(f[0]);
    CDKF_ASSIGN_OR_RETURN(int first, ParseIntegral(f[2], where, "first", 3));
    CDKF_ASSIGN_OR_RETURN(int last, ParseIntegral(f[3], where, "last", 4));
    e.first = first;
    e.last = last;
    if (e.first < 0) {
      return Status::InvalidArgument(where.Where() + ": field 'first' (3): negative frame " +
                                     std::to_string(e.first));
    }
    if (e.last < e.first) {
      return Status::InvalidArgument(where.Where() + ": field 'last' (4): frame range " +
                                     std::to_string(e.first) + ".." + std::to_string(e.last) +
                                     " is empty or negative");
    }
    if (e.last > kMaxFrame) return FrameRangeError(where, "last", 4, e.last);
    if (e.name.find('/') != std::string::npos || e.name == "." || e.name == "..") {
      return Status::InvalidArgument(where.Where() + ": field 'sequence' (1): '" + e.name +
                                     "' is not a plain file name");
    }
    auto [it, inserted] = seen.emplace(e.name, where.line);
    if (!inserted) {
      return Status::InvalidArgument(where.Where() + ": sequence '" + e.name +
                                     "' already listed on line " + std::to_string(it->second));
    }
    out.push_back(std::move(e));
  }
  return out;
}

namespace {
// TypeName without the allocation.
std::string_view ClassName(int type) {
  switch (type) {
    case 1:
      return "Pedestrian";
    case 2:
      return "Car";
    case 3:
      return "Cyclist";
    default:
      return "";
  }
}
}  // namespace

std::string TypeName(int type) { return std::string(ClassName(type)); }

namespace {

// ParseDetections over the lines that next(&line) gives, one after another (false: no more);
// `expected_rows` reserves the output.
template <typename NextLineFn>
Result<std::vector<DetectionRow>> ParseDetectionLines(NextLineFn next, size_t expected_rows,
                                                      const std::string& path) {
  static const char* kFields[15] = {"frame", "type", "x1", "y1", "x2", "y2", "score", "h",
                                    "w",     "l",    "x",  "y",  "z",  "ry", "alpha"};
  std::vector<DetectionRow> out;
  out.reserve(expected_rows);
  std::vector<std::string_view> f;
  std::string_view line;
  for (int number = 1; next(&line); ++number) {
    if (SkipLine(line)) continue;
    const LineRef where{path, number};
    SplitFieldsInto(Trim(line), ',', &f);
    if (f.size() != 15) {
      return CountError(where, f.size(),
                        "15 comma-separated fields 'frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,"
                        "ry,alpha'");
    }
    double v[15];
    for (int k = 0; k < 15; ++k) {
      if (k == 0 || k == 1) continue;
      CDKF_ASSIGN_OR_RETURN(double d, ParseDouble(f[k], where, kFields[k], k + 1));
      v[k] = d;
    }
    DetectionRow row;
    CDKF_ASSIGN_OR_RETURN(int frame, ParseFrame(f[0], where));
    CDKF_ASSIGN_OR_RETURN(int type, ParseIntegral(f[1], where, "type", 2));
    if (TypeName(type).empty()) {
      return Status::InvalidArgument(where.Where() + ": field 'type' (2): unknown class id " +
                                     std::string(f[1]) + " (1 Pedestrian, 2 Car, 3 Cyclist)");
    }
    static const int kBoxIndex[7] = {11, 12, 13, 10, 9, 8, 14};  // x y z l w h ry, 1-based
    CDKF_ASSIGN_OR_RETURN(Box3D box,
                          MakeBox(v[10], v[11], v[12], v[9], v[8], v[7], v[13], where, kBoxIndex));
    CDKF_RETURN_IF_ERROR(CheckResultSize(box, where.Where() + ": box"));
    row.frame = frame;
    tracker::Detection& d = row.detection;
    d.box = box;
    d.type = type;
    d.x1 = v[2];
    d.y1 = v[3];
    d.x2 = v[4];
    d.y2 = v[5];
    d.score = v[6];
    d.alpha = v[14];
    out.push_back(row);
  }
  return out;
}

}  // namespace

Result<std::vector<DetectionRow>> ParseDetections(const std::vector<std::string>& lines,
                                                  const std::string& path) {
  size_t i = 0;
  auto next = [&](std::string_view* line) {
    if (i == lines.size()) return false;
    *line = lines[i++];
    return true;
  };
  return ParseDetectionLines(next, lines.size(), path);
}

Result<std::vector<DetectionRow>> ReadDetections(const std::string& path) {
  Result<std::string> text = ReadText(path);
  if (!text.ok()) {
    if (text.status().code() == Status::Code::kNotFound) return std::vector<DetectionRow>{};
    return text.status();
  }
  std::string_view rest = *text;
  auto next = [&](std::string_view* line) { return NextLine(&rest, line); };
  // A detection line has about 100 characters.
  return ParseDetectionLines(next, text->size() / 64, path);
}

Result<std::vector<std::vector<tracker::Detection>>> GroupByFrame(
    const std::vector<DetectionRow>& rows, int first, int last, const std::string& path) {
  if (first < 0 || last < first) {
    return Status::InvalidArgument(path + ": frame range " + std::to_string(first) + ".." +
                                   std::to_string(last) + " is empty or negative");
  }
  std::vector<std::vector<tracker::Detection>> frames(static_cast<size_t>(last - first + 1));
  std::vector<int> count(frames.size(), 0);  // one allocation per frame, not a growth series
  for (const DetectionRow& r : rows) {
    if (r.frame >= first && r.frame <= last) ++count[r.frame - first];
  }
  for (size_t f = 0; f < frames.size(); ++f) frames[f].reserve(count[f]);
  for (const DetectionRow& r : rows) {
    if (r.frame < first || r.frame > last) {
      return Status::InvalidArgument(path + ": frame " + std::to_string(r.frame) +
                                     " is outside the seqmap range " + std::to_string(first) +
                                     ".." + std::to_string(last));
    }
    frames[r.frame - first].push_back(r.detection);
  }
  return frames;
}

Result<tracker::AgentFrames> ReadAgentFrames(const std::vector<std::string>& agent_dirs,
                                             const SeqmapEntry& entry) {
  tracker::AgentFrames out;
  for (const std::string& dir : agent_dirs) {
    const std::string path = dir + "/" + entry.name + ".txt";
    CDKF_ASSIGN_OR_RETURN(std::vector<DetectionRow> rows, ReadDetections(path));
    CDKF_ASSIGN_OR_RETURN(auto frames, GroupByFrame(rows, entry.first, entry.last, path));
    out.push_back(std::move(frames));
  }
  return out;
}

namespace {

// ParseTrackingLines over the lines that next(&line) gives (false: no more); `expected_rows`
// reserves the output.
template <typename NextLineFn>
Result<std::vector<eval::TrackingObject>> ParseTrackingLinesOf(NextLineFn next,
                                                               size_t expected_rows,
                                                               const std::string& path,
                                                               TrackingFileKind kind) {
  const bool results = kind == TrackingFileKind::kResults;
  static const char* kFields[18] = {"frame", "track_id", "type", "truncated", "occluded", "alpha",
                                    "x1",    "y1",       "x2",   "y2",        "h",        "w",
                                    "l",     "x",        "y",    "z",         "ry",       "score"};
  std::vector<eval::TrackingObject> out;
  out.reserve(expected_rows);
  std::map<std::pair<int, int>, int> first_line;  // (frame, id) -> line, results only
  std::vector<std::string_view> f;
  std::string_view line;
  for (int number = 1; next(&line); ++number) {
    if (SkipLine(line)) continue;
    const LineRef where{path, number};
    SplitFieldsInto(line, ' ', &f);
    if (results ? (f.size() != 17 && f.size() != 18) : f.size() < 17) {
      return CountError(where, f.size(),
                        results ? "17 or 18 space-separated fields (KITTI tracking + score)"
                                : "17 space-separated fields (KITTI tracking label)");
    }
    double v[18];
    for (int k = 3; k < 17; ++k) {
      CDKF_ASSIGN_OR_RETURN(double d, ParseDouble(f[k], where, kFields[k], k + 1));
      v[k] = d;
    }
    for (int k : {3, 4}) {  // integer levels, read as int(float(s)) like evaluate.py
      if (std::abs(v[k]) > 1e6) {
        return Status::InvalidArgument(where.Where() + ": field '" + kFields[k] + "' (" +
                                       std::to_string(k + 1) + "): level out of range, got '" +
                                       std::string(f[k]) + "'");
      }
    }
    eval::TrackingObject o;
    CDKF_ASSIGN_OR_RETURN(int frame, ParseFrame(f[0], where));
    CDKF_ASSIGN_OR_RETURN(int id, ParseIntegral(f[1], where, "track_id", 2));
    o.frame = frame;
    o.track_id = id;
    o.type = Lower(f[2]);
    // KITTI tracking truncation/occlusion are integer levels; evaluate.py reads int(float(s)).
    o.truncation = static_cast<int>(v[3]);
    o.occlusion = static_cast<int>(v[4]);
    o.alpha = v[5];
    o.x1 = v[6];
    o.y1 = v[7];
    o.x2 = v[8];
    o.y2 = v[9];
    if (o.type == "dontcare") {
      o.box = Box3D{v[13], v[14], v[15], v[12], v[11], v[10], v[16]};
    } else {
      static const int kBoxIndex[7] = {14, 15, 16, 13, 12, 11, 17};
      CDKF_ASSIGN_OR_RETURN(
          Box3D box, MakeBox(v[13], v[14], v[15], v[12], v[11], v[10], v[16], where, kBoxIndex));
      o.box = box;
    }
    if (results) {
      if (f.size() == 18) {
        CDKF_ASSIGN_OR_RETURN(double s, ParseDouble(f[17], where, "score", 18));
        o.score = s;
      } else {
        o.score = -1;
      }
      // evaluate.py checks (frame, id) uniqueness on every row it keeps, and it drops rows with
      // id -1 unless they are DontCare; the same rows are checked here.
      if (o.track_id != -1 || o.type == "dontcare") {
        auto [it, inserted] = first_line.emplace(std::make_pair(o.frame, o.track_id), where.line);
        if (!inserted) {
          return Status::InvalidArgument(where.Where() + ": field 'track_id' (2): id " +
                                         std::to_string(o.track_id) + " already used in frame " +
                                         std::to_string(o.frame) + " on line " +
                                         std::to_string(it->second));
        }
      }
    }
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace

Result<std::vector<eval::TrackingObject>> ParseTrackingLines(const std::vector<std::string>& lines,
                                                             const std::string& path,
                                                             TrackingFileKind kind) {
  size_t i = 0;
  auto next = [&](std::string_view* line) {
    if (i == lines.size()) return false;
    *line = lines[i++];
    return true;
  };
  return ParseTrackingLinesOf(next, lines.size(), path, kind);
}

Result<std::vector<eval::TrackingObject>> ReadTrackingFile(const std::string& path,
                                                           TrackingFileKind kind) {
  Result<std::string> text = ReadText(path);
  if (!text.ok()) {
    if (kind == TrackingFileKind::kResults && text.status().code() == Status::Code::kNotFound) {
      return std::vector<eval::TrackingObject>{};
    }
    return text.status();
  }
  std::string_view rest = *text;
  auto next = [&](std::string_view* line) { return NextLine(&rest, line); };
  // A tracking line has about 120 characters.
  return ParseTrackingLinesOf(next, text->size() / 80, path, kind);
}

namespace {

// Appends v as printf("%f") writes it: the sign (of every negative value and of -0), then
// PrintedMicros's integer as digits; larger values through std::to_chars with fixed six decimals
// (the same digits: it rounds the exact binary value half to even too); what is not finite
// through printf itself ("inf", "-nan", ...).
void AppendFixed6(double v, std::string* out) {
  char buf[std::numeric_limits<double>::max_exponent10 + 16];  // "%f" of 1e308 has 309 digits
  uint64_t q = 0;
  if (PrintedMicros(v, &q)) {
    char* end = buf + sizeof(buf);
    char* p = end;
    for (int i = 0; i < 6; ++i) {
      *--p = static_cast<char>('0' + q % 10);
      q /= 10;
    }
    *--p = '.';
    do {
      *--p = static_cast<char>('0' + q % 10);
      q /= 10;
    } while (q != 0);
    if (std::signbit(v)) *--p = '-';
    out->append(p, end);
  } else if (std::isfinite(v)) {
    const std::to_chars_result r =
        std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed, 6);
    out->append(buf, r.ptr);
  } else {
    const int n = std::snprintf(buf, sizeof(buf), "%f", v);
    out->append(buf, static_cast<size_t>(n));
  }
}

void AppendInt(long long v, std::string* out) {
  char buf[24];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, r.ptr);
}

// A class's name in a result file ("Unknown" for an unknown class).
std::string_view ResultTypeName(int type) {
  const std::string_view name = ClassName(type);
  return name.empty() ? "Unknown" : name;
}

}  // namespace

void AppendResultLine(int frame, const tracker::TrackOutput& t, std::string* out) {
  const tracker::Detection& info = t.info;
  AppendInt(frame, out);
  *out += ' ';
  AppendInt(t.id, out);
  *out += ' ';
  *out += ResultTypeName(info.type);
  *out += " 0 0";
  for (double v : {info.alpha, info.x1, info.y1, info.x2, info.y2, t.box.h, t.box.w, t.box.l,
                   t.box.x, t.box.y, t.box.z, t.box.yaw, info.score}) {
    *out += ' ';
    AppendFixed6(v, out);
  }
  *out += '\n';
}

std::string FormatResultLine(int frame, const tracker::TrackOutput& t) {
  std::string out;
  AppendResultLine(frame, t, &out);
  return out;
}

namespace {

// The shortest text that reads back as `v` (std::to_chars; "inf" / "nan" for what is not finite,
// which the readers refuse).
std::string Shortest(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  return ec == std::errc() ? std::string(buf, end) : std::string("nan");
}

// KITTI's spelling of a lower-cased type.
std::string KittiTypeName(const std::string& type) {
  static const std::map<std::string, std::string> kNames = {
      {"car", "Car"},           {"van", "Van"},
      {"truck", "Truck"},       {"pedestrian", "Pedestrian"},
      {"cyclist", "Cyclist"},   {"person_sitting", "Person_sitting"},
      {"tram", "Tram"},         {"misc", "Misc"},
      {"dontcare", "DontCare"},
  };
  const auto it = kNames.find(type);
  return it != kNames.end() ? it->second : type;
}

}  // namespace

std::string FormatDetectionLine(int frame, const tracker::Detection& d) {
  std::string line = std::to_string(frame) + "," + std::to_string(d.type);
  for (double v : {d.x1, d.y1, d.x2, d.y2, d.score, d.box.h, d.box.w, d.box.l, d.box.x, d.box.y,
                   d.box.z, d.box.yaw, d.alpha}) {
    line += ",";
    line += Shortest(v);
  }
  line += "\n";
  return line;
}

std::string FormatTrackingLine(const eval::TrackingObject& o, TrackingFileKind kind) {
  const Box3D& b = o.box;
  std::string out;
  AppendInt(o.frame, &out);
  out += ' ';
  AppendInt(o.track_id, &out);
  out += ' ';
  out += KittiTypeName(o.type);
  out += ' ';
  AppendInt(o.truncation, &out);
  out += ' ';
  AppendInt(o.occlusion, &out);
  for (double v : {o.alpha, o.x1, o.y1, o.x2, o.y2, b.h, b.w, b.l, b.x, b.y, b.z, b.yaw}) {
    out += ' ';
    AppendFixed6(v, &out);
  }
  if (kind == TrackingFileKind::kResults) {
    out += ' ';
    AppendFixed6(o.score, &out);
  }
  out += '\n';
  return out;
}

eval::TrackingObject ToResultObject(int frame, const tracker::TrackOutput& t) {
  // The value a result file's "%f" carries: PrintedMicros's q / 10^6, which is what strtod of
  // "q x 10^-6" gives (the correctly rounded quotient, as IEEE division of the exact q by 10^6 is).
  // Larger values go through std::to_chars (prints what printf("%f") prints) and std::from_chars
  // (reads as strtod does); not finite values print as inf / nan, as "%f" does.
  auto printed = [](double v) {
    if (!std::isfinite(v)) return v;
    uint64_t q = 0;
    if (PrintedMicros(v, &q)) return std::copysign(static_cast<double>(q) / 1e6, v);
    char buf[std::numeric_limits<double>::max_exponent10 + 16];  // "%f" of 1e308 has 309 digits
    const std::to_chars_result w =
        std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed, 6);
    double out = 0;
    std::from_chars(buf, w.ptr, out);
    return out;
  };
  eval::TrackingObject o;
  o.frame = frame;
  o.track_id = t.id;
  std::string type = TypeName(t.info.type);
  o.type = Lower(type.empty() ? "Unknown" : type);
  o.alpha = printed(t.info.alpha);
  o.x1 = printed(t.info.x1);
  o.y1 = printed(t.info.y1);
  o.x2 = printed(t.info.x2);
  o.y2 = printed(t.info.y2);
  o.box = Box3D{printed(t.box.x), printed(t.box.y), printed(t.box.z),  printed(t.box.l),
                printed(t.box.w), printed(t.box.h), printed(t.box.yaw)};
  o.score = printed(t.info.score);
  return o;
}

Status CheckResultSize(const Box3D& box, const std::string& where) {
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"l", box.l}, {"w", box.w}, {"h", box.h}}) {
    if (value < kMinBoxSize) {
      char text[32];
      std::snprintf(text, sizeof text, "%g", value);
      return Status::InvalidArgument(where + "." + name + ": " + text +
                                     " is below 1e-06 m, the smallest size a result file can "
                                     "carry (sizes are written with six decimals)");
    }
  }
  return Status::Ok();
}

Status WriteTextFile(const std::string& path, const std::string& contents) {
  std::string tmp = path + ".tmp.XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0)
    return Status::IoError(path +
                           ": cannot create a temporary file beside it: " + std::strerror(errno));
  auto fail = [&](const std::string& what) {
    const std::string reason = std::strerror(errno);
    ::close(fd);
    ::unlink(tmp.c_str());
    return Status::IoError(tmp + ": " + what + ": " + reason);
  };
  const mode_t mask = ::umask(0);
  ::umask(mask);
  if (::fchmod(fd, 0644 & ~mask) != 0) return fail("cannot set its mode");
  for (size_t done = 0; done < contents.size();) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return fail("write failed");
    done += static_cast<size_t>(n);
  }
  if (::close(fd) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(tmp.c_str());
    return Status::IoError(tmp + ": write failed: " + reason);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(tmp.c_str());
    return Status::IoError(path + ": cannot rename from " + tmp + ": " + reason);
  }
  return Status::Ok();
}

}  // namespace cdkf::dataset
