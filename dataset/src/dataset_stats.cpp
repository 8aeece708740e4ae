#include "cdkf/dataset/dataset_stats.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <numeric>
#include <set>
#include <system_error>
#include <utility>

#include "cdkf/dataset/kitti_io.h"

namespace cdkf::dataset {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Fraction(int64_t part, int64_t whole) {
  return whole == 0 ? kNaN : static_cast<double>(part) / static_cast<double>(whole);
}

// A box centre in the bird's-eye-view plane (file x forward, file z lateral).
struct BevPoint {
  double x = 0;  // [m]
  double z = 0;  // [m]
};

BevPoint Bev(const Box3D& box) { return {box.x, box.z}; }

// matched[i] is 1 when some target lies within `radius` of queries[i] (inclusive). A sweep over
// the targets sorted by x: each query only looks at targets with |dx| <= radius.
std::vector<uint8_t> AnyWithin(const std::vector<BevPoint>& queries, std::vector<BevPoint> targets,
                               double radius) {
  std::vector<uint8_t> matched(queries.size(), 0);
  if (targets.empty()) return matched;
  std::sort(targets.begin(), targets.end(),
            [](const BevPoint& a, const BevPoint& b) { return a.x < b.x; });
  const double r2 = radius * radius;
  for (size_t i = 0; i < queries.size(); ++i) {
    const BevPoint& q = queries[i];
    auto it = std::lower_bound(targets.begin(), targets.end(), q.x - radius,
                               [](const BevPoint& t, double x) { return t.x < x; });
    for (; it != targets.end() && it->x <= q.x + radius; ++it) {
      const double dx = it->x - q.x;
      const double dz = it->z - q.z;
      if (dx * dx + dz * dz <= r2) {
        matched[i] = 1;
        break;
      }
    }
  }
  return matched;
}

bool IsGroundTruthBox(const eval::TrackingObject& o) { return o.type != "dontcare"; }

// Per-agent running totals.
struct AgentCounts {
  std::vector<double> scores;
  int64_t low_scores = 0;
  int64_t matched_detections = 0;
  int64_t matched_gt = 0;
};

Status CheckShape(const StatsInput& input, const StatsSequence& seq) {
  const std::string where = "sequence '" + seq.name + "'";
  if (seq.num_frames < 0) {
    return Status::InvalidArgument(where + ": negative frame count " +
                                   std::to_string(seq.num_frames));
  }
  if (seq.detections.size() != input.agents.size()) {
    return Status::InvalidArgument(where + ": detections of " +
                                   std::to_string(seq.detections.size()) + " agents, expected " +
                                   std::to_string(input.agents.size()));
  }
  for (size_t a = 0; a < seq.detections.size(); ++a) {
    if (seq.detections[a].size() != static_cast<size_t>(seq.num_frames)) {
      return Status::InvalidArgument(where + ": agent '" + input.agents[a] + "' has " +
                                     std::to_string(seq.detections[a].size()) +
                                     " frames of detections, expected " +
                                     std::to_string(seq.num_frames));
    }
  }
  for (const eval::TrackingObject& o : seq.ground_truth) {
    if (IsGroundTruthBox(o) && (o.frame < seq.first || o.frame >= seq.first + seq.num_frames)) {
      return Status::InvalidArgument(where + ": ground-truth frame " + std::to_string(o.frame) +
                                     " is outside the frame range " + std::to_string(seq.first) +
                                     ".." + std::to_string(seq.first + seq.num_frames - 1));
    }
  }
  return Status::Ok();
}

}  // namespace

double NearestRankPercentile(const std::vector<double>& sorted, int percent) {
  if (sorted.empty()) return kNaN;
  const int64_t n = static_cast<int64_t>(sorted.size());
  // Integer ceil(p n / 100) so that, e.g., p90 of 10 values is exactly rank 9.
  const int64_t rank = std::max<int64_t>(1, (percent * n + 99) / 100);
  return sorted[static_cast<size_t>(std::min(rank, n) - 1)];
}

Distribution Summarize(std::vector<double> values) {
  Distribution d;
  d.count = static_cast<int64_t>(values.size());
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  d.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(d.count);
  d.min = values.front();
  d.p25 = NearestRankPercentile(values, 25);
  d.median = NearestRankPercentile(values, 50);
  d.p75 = NearestRankPercentile(values, 75);
  d.p90 = NearestRankPercentile(values, 90);
  d.max = values.back();
  return d;
}

Result<DatasetStats> ComputeStats(const StatsInput& input) {
  const size_t num_agents = input.agents.size();
  DatasetStats s;
  s.sequences = static_cast<int64_t>(input.sequences.size());
  s.agents = input.agents;

  std::vector<double> gt_per_frame;
  std::vector<double> trajectory_lengths;
  std::vector<double> ranges;
  std::array<int64_t, kRangeBins> range_counts{};
  std::vector<int64_t> seen_counts(num_agents + 1, 0);
  std::vector<AgentCounts> agent(num_agents);

  std::vector<std::vector<BevPoint>> gt_frames;
  std::vector<BevPoint> det_points;
  std::vector<int> seen;
  for (const StatsSequence& seq : input.sequences) {
    CDKF_RETURN_IF_ERROR(CheckShape(input, seq));
    s.frames += seq.num_frames;

    gt_frames.assign(static_cast<size_t>(seq.num_frames), {});
    std::map<int, int64_t> rows_per_track;
    for (const eval::TrackingObject& o : seq.ground_truth) {
      if (!IsGroundTruthBox(o)) continue;
      gt_frames[static_cast<size_t>(o.frame - seq.first)].push_back(Bev(o.box));
      ++rows_per_track[o.track_id];
      const double range = std::hypot(o.box.x, o.box.z);
      ranges.push_back(range);
      const int bin = static_cast<int>(
          std::min(std::floor(range / kRangeBinWidth), static_cast<double>(kRangeBins - 1)));
      ++range_counts[static_cast<size_t>(bin)];
    }
    s.trajectories += static_cast<int64_t>(rows_per_track.size());
    for (const auto& [id, rows] : rows_per_track) {
      trajectory_lengths.push_back(static_cast<double>(rows));
    }

    for (size_t f = 0; f < gt_frames.size(); ++f) {
      const std::vector<BevPoint>& gt = gt_frames[f];
      gt_per_frame.push_back(static_cast<double>(gt.size()));
      seen.assign(gt.size(), 0);
      for (size_t a = 0; a < num_agents; ++a) {
        const std::vector<tracker::Detection>& dets = seq.detections[a][f];
        AgentCounts& c = agent[a];
        det_points.clear();
        for (const tracker::Detection& d : dets) {
          det_points.push_back(Bev(d.box));
          c.scores.push_back(d.score);
          if (d.score < kLowScore) ++c.low_scores;
        }
        for (uint8_t m : AnyWithin(det_points, gt, kMatchRadius)) c.matched_detections += m;
        const std::vector<uint8_t> gt_matched = AnyWithin(gt, det_points, kMatchRadius);
        for (size_t g = 0; g < gt.size(); ++g) {
          c.matched_gt += gt_matched[g];
          seen[g] += gt_matched[g];
        }
      }
      for (int k : seen) ++seen_counts[static_cast<size_t>(k)];
    }
  }

  s.gt_boxes = static_cast<int64_t>(ranges.size());
  s.gt_per_frame = Summarize(std::move(gt_per_frame));
  s.trajectory_length = Summarize(std::move(trajectory_lengths));
  s.gt_range = Summarize(std::move(ranges));
  for (int k = 0; k < kRangeBins; ++k) {
    s.range_histogram[static_cast<size_t>(k)] = Fraction(range_counts[k], s.gt_boxes);
  }
  for (size_t a = 0; a < num_agents; ++a) {
    AgentCounts& c = agent[a];
    AgentStats as;
    as.name = input.agents[a];
    as.detections = static_cast<int64_t>(c.scores.size());
    as.detections_per_frame = Fraction(as.detections, s.frames);
    as.low_score_fraction = Fraction(c.low_scores, as.detections);
    as.precision_2m = Fraction(c.matched_detections, as.detections);
    as.recall_2m = Fraction(c.matched_gt, s.gt_boxes);
    as.score = Summarize(std::move(c.scores));
    s.per_agent.push_back(std::move(as));
  }
  for (int64_t n : seen_counts) s.seen_by_count.push_back(Fraction(n, s.gt_boxes));
  s.seen_by_none = s.seen_by_count.front();
  s.seen_by_one = num_agents >= 1 ? s.seen_by_count[1] : Fraction(0, s.gt_boxes);
  s.seen_by_all = s.seen_by_count.back();
  return s;
}

Result<std::vector<std::string>> ListAgents(const std::string& detection_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(detection_dir, ec)) return std::vector<std::string>{};
  if (!fs::is_directory(detection_dir, ec)) {
    return Status::InvalidArgument(detection_dir + ": not a directory");
  }
  std::vector<std::string> others;
  bool has_ego = false;
  fs::directory_iterator it(detection_dir, ec);
  for (; !ec && it != fs::directory_iterator(); it.increment(ec)) {
    std::error_code type_ec;
    if (!it->is_directory(type_ec)) continue;
    const std::string name = it->path().filename().string();
    if (name == "ego") {
      has_ego = true;
    } else {
      others.push_back(name);
    }
  }
  if (ec) return Status::IoError(detection_dir + ": cannot list: " + ec.message());
  std::sort(others.begin(), others.end());
  std::vector<std::string> agents;
  if (has_ego) agents.push_back("ego");
  agents.insert(agents.end(), others.begin(), others.end());
  return agents;
}

Result<StatsInput> LoadStatsInput(const StatsFiles& files) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(files.label_dir, ec)) {
    return Status::NotFound("label folder " + files.label_dir + ": not a directory");
  }
  for (const std::string& d : files.agent_dirs) {
    if (!fs::is_directory(d, ec)) {
      return Status::NotFound("detection folder " + d + ": not a directory");
    }
  }
  if (files.agent_names.size() != files.agent_dirs.size()) {
    return Status::InvalidArgument(std::to_string(files.agent_names.size()) + " agent names for " +
                                   std::to_string(files.agent_dirs.size()) + " folders");
  }
  CDKF_ASSIGN_OR_RETURN(std::vector<SeqmapEntry> seqmap, ReadSeqmap(files.seqmap));
  StatsInput input;
  input.agents = files.agent_names;
  for (const SeqmapEntry& e : seqmap) {
    StatsSequence seq;
    seq.name = e.name;
    seq.first = e.first;
    seq.num_frames = e.num_frames();
    const std::string label_path = (fs::path(files.label_dir) / (e.name + ".txt")).string();
    CDKF_ASSIGN_OR_RETURN(auto gt, ReadTrackingFile(label_path, TrackingFileKind::kLabels));
    for (const eval::TrackingObject& o : gt) {
      if (IsGroundTruthBox(o) && (o.frame < e.first || o.frame > e.last)) {
        return Status::InvalidArgument(label_path + ": frame " + std::to_string(o.frame) +
                                       " is outside the seqmap range " + std::to_string(e.first) +
                                       ".." + std::to_string(e.last));
      }
    }
    seq.ground_truth = std::move(gt);
    CDKF_ASSIGN_OR_RETURN(seq.detections, ReadAgentFrames(files.agent_dirs, e));
    input.sequences.push_back(std::move(seq));
  }
  return input;
}

Result<StatsInput> LoadStatsInput(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return Status::NotFound(dir + ": not a directory");
  const fs::path root(dir);
  StatsFiles files;
  files.seqmap = (root / "seqmap.txt").string();
  files.label_dir = (root / "label").string();
  const std::string detection_dir = (root / "detection").string();
  CDKF_ASSIGN_OR_RETURN(files.agent_names, ListAgents(detection_dir));
  for (const std::string& agent : files.agent_names) {
    files.agent_dirs.push_back((fs::path(detection_dir) / agent).string());
  }
  return LoadStatsInput(files);
}

std::string DetectionClass(const tracker::Detection& d) {
  std::string name = TypeName(d.type);
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

std::vector<std::string> ClassesOf(const StatsInput& input) {
  std::set<std::string> present;
  for (const StatsSequence& seq : input.sequences) {
    for (const eval::TrackingObject& o : seq.ground_truth) {
      if (IsGroundTruthBox(o)) present.insert(o.type);
    }
    for (const auto& agent : seq.detections) {
      for (const auto& frame : agent) {
        for (const tracker::Detection& d : frame) present.insert(DetectionClass(d));
      }
    }
  }
  std::vector<std::string> classes;
  for (const char* c : {"car", "pedestrian", "cyclist"}) {
    if (present.erase(c) > 0) classes.push_back(c);
  }
  classes.insert(classes.end(), present.begin(), present.end());  // std::set: in name order
  return classes;
}

StatsInput OfClass(const StatsInput& input, const std::string& name) {
  StatsInput out;
  out.agents = input.agents;
  for (const StatsSequence& seq : input.sequences) {
    StatsSequence s;
    s.name = seq.name;
    s.first = seq.first;
    s.num_frames = seq.num_frames;
    for (const eval::TrackingObject& o : seq.ground_truth) {
      if (o.type == name) s.ground_truth.push_back(o);
    }
    s.detections.resize(seq.detections.size());
    for (size_t a = 0; a < seq.detections.size(); ++a) {
      s.detections[a].resize(seq.detections[a].size());
      for (size_t f = 0; f < seq.detections[a].size(); ++f) {
        for (const tracker::Detection& d : seq.detections[a][f]) {
          if (DetectionClass(d) == name) s.detections[a][f].push_back(d);
        }
      }
    }
    out.sequences.push_back(std::move(s));
  }
  return out;
}

Result<std::vector<ClassStats>> ComputeClassStats(const StatsInput& input) {
  std::vector<ClassStats> out;
  for (const std::string& c : ClassesOf(input)) {
    CDKF_ASSIGN_OR_RETURN(DatasetStats s, ComputeStats(OfClass(input, c)));
    out.push_back({c, std::move(s)});
  }
  return out;
}

Result<DatasetStats> ComputeDatasetStats(const std::string& dir) {
  CDKF_ASSIGN_OR_RETURN(StatsInput input, LoadStatsInput(dir));
  return ComputeStats(input);
}

}  // namespace cdkf::dataset
