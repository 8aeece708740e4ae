// Readers and writers for the text formats of AB3DMOT and the KITTI tracking benchmark, which
// V2V4Real reuses. The column orders of these files live here and nowhere else.
//
//  * seqmap:          "SSSS empty FIRST LAST" per line; frame count LAST - FIRST + 1.
//  * detection file:  AB3DMOT, 15 comma-separated fields
//                     frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,ry,alpha (type 1/2/3).
//  * label file:      KITTI tracking, 17 space-separated fields
//                     frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z ry.
//  * result file:     the 17 label fields plus a score (18 fields; 17 means score -1).
//
// Frame numbers (seqmap FIRST and LAST, the first field of every other line) are integers in
// [0, 999999]: the evaluation allocates per frame number.
//
// Every malformed line is an InvalidArgument error naming the file, the line number and the
// field. A missing detection or result file is legal and reads as empty (no boxes); a missing
// label file or seqmap is NotFound. Blank lines and lines starting with '#' are skipped.
#pragma once

#include <string>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::dataset {

struct SeqmapEntry {
  std::string name;  // e.g. "0000"
  int first = 0;     // first frame
  int last = 0;      // last frame as written in the file
  int num_frames() const { return last - first + 1; }
};

Result<std::vector<SeqmapEntry>> ReadSeqmap(const std::string& path);

// The readers' parsers over lines already read (the Python module's arrays, as text): the same
// checks and errors, which name `path` and the line number (from 1).
Result<std::vector<SeqmapEntry>> ParseSeqmap(const std::vector<std::string>& lines,
                                             const std::string& path);

struct DetectionRow {
  int frame = 0;
  tracker::Detection detection;
};

// Reads an AB3DMOT detection file; a missing file yields no rows.
Result<std::vector<DetectionRow>> ReadDetections(const std::string& path);
Result<std::vector<DetectionRow>> ParseDetections(const std::vector<std::string>& lines,
                                                  const std::string& path);

// Groups rows by frame: element f holds the detections of frame first + f, in file order.
// Rows outside [first, last] are returned as an error naming the frame.
Result<std::vector<std::vector<tracker::Detection>>> GroupByFrame(
    const std::vector<DetectionRow>& rows, int first, int last, const std::string& path);

// Reads DIR/<sequence>.txt of every agent folder and groups each by frame over the seqmap range:
// result[a][f] holds agent a's detections of frame entry.first + f. Missing files are empty.
Result<tracker::AgentFrames> ReadAgentFrames(const std::vector<std::string>& agent_dirs,
                                             const SeqmapEntry& entry);

enum class TrackingFileKind { kLabels, kResults };

// Reads a KITTI tracking label file (missing: NotFound) or a result file (missing: empty). Types
// are lower-cased. A result file that repeats a track id within a frame is an error naming both
// lines.
Result<std::vector<eval::TrackingObject>> ReadTrackingFile(const std::string& path,
                                                           TrackingFileKind kind);
Result<std::vector<eval::TrackingObject>> ParseTrackingLines(const std::vector<std::string>& lines,
                                                             const std::string& path,
                                                             TrackingFileKind kind);

// KITTI class name of an AB3DMOT detection type id ("Car" for 2), or "" when unknown.
std::string TypeName(int type);

// One detection line in AB3DMOT's format (frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,ry,alpha,
// newline included), each number in the shortest form that reads back as the same double.
std::string FormatDetectionLine(int frame, const tracker::Detection& detection);
// One KITTI tracking line of `object`: a label line (17 fields) or, for kResults, a result line
// (18, with the score), numbers with %f as cdkf track writes them; the type in KITTI's spelling
// ("car" -> "Car", "dontcare" -> "DontCare", "person_sitting" -> "Person_sitting"), any other as
// given. For a car track this is FormatResultLine's line.
std::string FormatTrackingLine(const eval::TrackingObject& object, TrackingFileKind kind);
// One result line in AB3DMOT's eval-file format ('%d %d %s 0 0 %f ... %f', newline included).
std::string FormatResultLine(int frame, const tracker::TrackOutput& track);
// The same line appended to *out: the bytes printf writes, made with std::to_chars (fixed, six
// decimals, correctly rounded as glibc's printf is) and without a temporary string.
void AppendResultLine(int frame, const tracker::TrackOutput& track, std::string* out);

// The result object a result file line of `track` reads back as (ReadTrackingFile of
// FormatResultLine): class "car" for Car, 2D box zero, box and score at the file's %f precision.
eval::TrackingObject ToResultObject(int frame, const tracker::TrackOutput& track);

// The smallest box size a result file carries: FormatResultLine writes sizes with %f (six
// decimals), so a size below 1e-6 m would be written as 0.000000 and then refused when the file is
// read back. Input boxes below it are refused where they come in (CheckResultSize).
using ::cdkf::kMinBoxSize;  // 1e-6 m (geometry/box.h)
// InvalidArgument "<where>.<l|w|h>: <value> is below 1e-06 m, ..." for a size below kMinBoxSize.
Status CheckResultSize(const Box3D& box, const std::string& where);

// Writes `contents` to `path` through a temporary file beside it that is created exclusively
// (mkstemp: a new name, O_EXCL, never a file or symlink planted in a shared folder), then renamed
// over `path`, so a reader sees the old file or the new one, never part of one. The file gets
// mode 0644 minus the umask, like a file the shell creates. `path` itself may be replaced even if
// it is a symlink (rename replaces the link, not its target).
Status WriteTextFile(const std::string& path, const std::string& contents);

}  // namespace cdkf::dataset
