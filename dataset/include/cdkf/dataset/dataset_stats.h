// Descriptive statistics of a (cooperative) tracking data set, over all classes and per class,
// used to calibrate a synthetic scene generator against the real data (`cdkf dataset-stats`).
//
// Two layouts:
//  * The V2V4Real layout, read by ComputeDatasetStats(dir) / LoadStatsInput(dir):
//      dir/seqmap.txt                  "SSSS empty FIRST LAST" per sequence
//      dir/label/SSSS.txt              KITTI tracking labels (a missing file is an error)
//      dir/detection/<agent>/SSSS.txt  AB3DMOT detections in the ego frame (missing: none)
//    Agents are the sub-folders of dir/detection/: "ego" first, the others sorted by name; a
//    data set without a detection/ folder has no agents.
//  * Folders as `cdkf track` and `cdkf eval` take them (KITTI: one detection folder, the label
//    folder and a seqmap anywhere), read by LoadStatsInput(StatsFiles): the same files, each
//    agent's folder and the label folder named one by one.
//
// Classes: a ground-truth box's class is its label type, lower-cased ("car", "van", "person",
// ... as KITTI names them); a detection's is the KITTI name of its type id, lower-cased ("car"
// for 2). The statistics of a class (OfClass) keep only that class's boxes on both sides, so its
// precision and recall match within the class; the statistics over all classes match across
// classes.
//
// Conventions:
//   * The bird's-eye-view (BEV) plane is the file's (x, z) plane (x forward, z lateral); the ego
//     is at the origin, so the range of a box is hypot(x, z) of its centre.
//   * Ground-truth boxes are all label rows except DontCare (V2V4Real has Car only). A
//     trajectory is a distinct (sequence, track id); its length is its number of label rows.
//   * A detection and a ground-truth box "match" when their BEV centres are at most kMatchRadius
//     apart in the same frame (centre distance only: no class, size or one-to-one assignment).
//   * Percentiles are nearest-rank on the sorted values: the p-th percentile of n values is the
//     value of rank ceil(p * n / 100) (1-based, at least 1). So the median of an even count is
//     the lower of the two middle values, and every percentile is one of the values.
//   * Statistics of an empty sample (a mean, a percentile, a fraction of nothing) are NaN.
//
// Everything here is a pure function of its arguments except ComputeDatasetStats(dir) and
// LoadStatsInput, which read files; all are thread-compatible.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf::dataset {

inline constexpr double kMatchRadius = 2.0;     // [m] BEV centre distance of a match
inline constexpr double kLowScore = 0.3;        // scores below this count as "low"
inline constexpr double kRangeBinWidth = 10.0;  // [m] width of a range-histogram bin
inline constexpr int kRangeBins = 11;           // 0-10, 10-20, ..., 90-100, >= 100 m

// Nearest-rank summary of a sample of values.
struct Distribution {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  int64_t count = 0;
  double mean = kNaN;
  double min = kNaN;
  double p25 = kNaN;
  double median = kNaN;  // p50
  double p75 = kNaN;
  double p90 = kNaN;
  double max = kNaN;
};

// Summarises `values` (any order). An empty sample has count 0 and NaN statistics.
Distribution Summarize(std::vector<double> values);

// The nearest-rank `percent`-th percentile of `sorted` (ascending): sorted[ceil(p n / 100) - 1],
// sorted[0] for p = 0. NaN when empty. REQUIRES: 0 <= percent <= 100.
double NearestRankPercentile(const std::vector<double>& sorted, int percent);

struct AgentStats {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::string name;
  int64_t detections = 0;
  double detections_per_frame = kNaN;  // detections / frames of the data set
  Distribution score;                  // of the detection scores
  double low_score_fraction = kNaN;    // fraction of scores < kLowScore
  double precision_2m = kNaN;          // fraction of detections matching some gt box of their frame
  double recall_2m = kNaN;  // fraction of gt boxes matched by some detection of this agent
};

struct DatasetStats {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  int64_t sequences = 0;
  int64_t frames = 0;               // sum of the seqmap frame counts
  std::vector<std::string> agents;  // "ego" first
  int64_t gt_boxes = 0;
  Distribution gt_per_frame;       // over every frame, empty ones included
  int64_t trajectories = 0;        // distinct (sequence, track id)
  Distribution trajectory_length;  // [frames] label rows per trajectory
  Distribution gt_range;           // [m] hypot(x, z) of each gt box
  // Fraction of gt boxes per range bin: bin k holds [10 k, 10 (k + 1)) m, the last one >= 100 m.
  std::array<double, kRangeBins> range_histogram{};
  std::vector<AgentStats> per_agent;  // in the order of `agents`
  // seen_by_count[k]: fraction of gt boxes matched by exactly k agents, k = 0 .. agents.size().
  std::vector<double> seen_by_count;
  double seen_by_none = kNaN;  // seen_by_count[0]
  double seen_by_one = kNaN;   // seen_by_count[1] (0 when there are no agents)
  double seen_by_all = kNaN;   // seen_by_count[agents.size()] (equals seen_by_one for 1 agent)
};

// One sequence, already loaded.
struct StatsSequence {
  std::string name;  // for error messages
  int first = 0;     // first frame number (seqmap FIRST)
  int num_frames = 0;
  // Label rows; each frame must lie in [first, first + num_frames). DontCare rows are ignored.
  std::vector<eval::TrackingObject> ground_truth;
  // detections[a][f]: agent a's detections of frame first + f. REQUIRES (checked): one entry
  // per agent, each of num_frames frames.
  tracker::AgentFrames detections;
};

struct StatsInput {
  std::vector<std::string> agents;
  std::vector<StatsSequence> sequences;
};

// The statistics of in-memory data. Errors (InvalidArgument) name the sequence for a gt frame
// outside its range or detections whose shape disagrees with the agents and frame count.
Result<DatasetStats> ComputeStats(const StatsInput& input);

// Lists the agents of `detection_dir` ("ego" first, the others by name); none when the folder is
// missing.
Result<std::vector<std::string>> ListAgents(const std::string& detection_dir);

// Reads a data set in the V2V4Real layout with the readers of kitti_io.h. Errors are theirs
// (file, line, field) or NotFound naming `dir` when it is not a directory.
Result<StatsInput> LoadStatsInput(const std::string& dir);

// The files of a data set named one by one (the second layout above).
struct StatsFiles {
  std::string seqmap;     // seqmap file
  std::string label_dir;  // label folder: SSSS.txt per sequence of the seqmap (required)
  std::vector<std::string> agent_names;  // in the order given, ego first by convention
  std::vector<std::string> agent_dirs;   // agent_dirs[a]: agent a's folder of SSSS.txt
};

// Reads the files of `files`. Errors are the readers' (file, line, field), or NotFound naming a
// label folder or agent folder that is not a directory.
Result<StatsInput> LoadStatsInput(const StatsFiles& files);

// The class of a detection: the KITTI name of its type id, lower-cased ("car" for 2).
std::string DetectionClass(const tracker::Detection& d);

// The classes of the ground truth (DontCare left out) and the detections: car, pedestrian,
// cyclist first (those present), then the others in name order.
std::vector<std::string> ClassesOf(const StatsInput& input);

// `input` with only the ground truth and detections of class `name`.
StatsInput OfClass(const StatsInput& input, const std::string& name);

// The statistics of one class.
struct ClassStats {
  std::string name;
  DatasetStats stats;
};

// ComputeStats of OfClass(input, c) for each c of ClassesOf(input), in that order.
Result<std::vector<ClassStats>> ComputeClassStats(const StatsInput& input);

// LoadStatsInput followed by ComputeStats.
Result<DatasetStats> ComputeDatasetStats(const std::string& dir);

}  // namespace cdkf::dataset
