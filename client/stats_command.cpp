// cdkf dataset-stats: statistics of a data set, over all classes and per class, alone or side by
// side with a second one (to calibrate a synthetic scene generator against the real data). The
// data set is a folder in the V2V4Real layout or the folders cdkf track and cdkf eval take
// (--det, --labels, --seqmap: KITTI).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/dataset/dataset_stats.h"
#include "commands.h"

namespace cdkf::client {

namespace {

using dataset::AgentStats;
using dataset::ClassStats;
using dataset::DatasetStats;
using dataset::Distribution;

// A data set's statistics over all classes and per class.
struct StatsOfDataSet {
  DatasetStats all;
  std::vector<ClassStats> classes;
};

constexpr const char* kPrefix = "cdkf dataset-stats: ";

// One "statistic | value" row: a number printed with `decimals` digits, or a text.
struct Row {
  std::string label;
  double value = 0;
  int decimals = 0;
  std::optional<std::string> text;  // set for non-numeric rows (no ratio)
};

Row Num(std::string label, double value, int decimals) {
  return Row{std::move(label), value, decimals, std::nullopt};
}

std::string FormatNumber(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::string Cell(const Row& r) { return r.text ? *r.text : FormatNumber(r.value, r.decimals); }

std::string Join(const std::vector<std::string>& names) {
  if (names.empty()) return "(none)";
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::string RangeBinLabel(int k) {
  const int lo = static_cast<int>(k * dataset::kRangeBinWidth);
  if (k == dataset::kRangeBins - 1) return "gt range >= " + std::to_string(lo) + " m (fraction)";
  const int hi = static_cast<int>((k + 1) * dataset::kRangeBinWidth);
  return "gt range " + std::to_string(lo) + "-" + std::to_string(hi) + " m (fraction)";
}

// Rows of one agent, labelled "agent <label>: ...".
void AppendAgentRows(const AgentStats& a, const std::string& label, std::vector<Row>& rows) {
  const std::string p = "agent " + label + ": ";
  rows.push_back(Num(p + "detections", static_cast<double>(a.detections), 0));
  rows.push_back(Num(p + "detections per frame", a.detections_per_frame, 3));
  rows.push_back(Num(p + "score mean", a.score.mean, 3));
  rows.push_back(Num(p + "score p25", a.score.p25, 3));
  rows.push_back(Num(p + "score p50", a.score.median, 3));
  rows.push_back(Num(p + "score p75", a.score.p75, 3));
  rows.push_back(Num(p + "scores < 0.3 (fraction)", a.low_score_fraction, 4));
  rows.push_back(Num(p + "precision@2m", a.precision_2m, 4));
  rows.push_back(Num(p + "recall@2m", a.recall_2m, 4));
}

// All rows of one data set; agent i is labelled agent_labels[i].
std::vector<Row> StatRows(const DatasetStats& s, const std::vector<std::string>& agent_labels) {
  std::vector<Row> rows;
  auto count = [&](const std::string& label, int64_t v) {
    rows.push_back(Num(label, static_cast<double>(v), 0));
  };
  count("sequences", s.sequences);
  count("frames", s.frames);
  rows.push_back(Row{"agents", 0, 0, Join(s.agents)});
  count("gt boxes", s.gt_boxes);
  rows.push_back(Num("gt boxes per frame: mean", s.gt_per_frame.mean, 3));
  rows.push_back(Num("gt boxes per frame: median", s.gt_per_frame.median, 0));
  rows.push_back(Num("gt boxes per frame: p90", s.gt_per_frame.p90, 0));
  count("trajectories", s.trajectories);
  rows.push_back(Num("trajectory length [frames]: mean", s.trajectory_length.mean, 2));
  rows.push_back(Num("trajectory length [frames]: median", s.trajectory_length.median, 0));
  rows.push_back(Num("trajectory length [frames]: p90", s.trajectory_length.p90, 0));
  rows.push_back(Num("gt range [m]: mean", s.gt_range.mean, 2));
  rows.push_back(Num("gt range [m]: median", s.gt_range.median, 2));
  rows.push_back(Num("gt range [m]: p90", s.gt_range.p90, 2));
  rows.push_back(Num("gt range [m]: max", s.gt_range.max, 2));
  for (int k = 0; k < dataset::kRangeBins; ++k) {
    rows.push_back(Num(RangeBinLabel(k), s.range_histogram[static_cast<size_t>(k)], 4));
  }
  for (size_t a = 0; a < s.per_agent.size(); ++a) {
    AppendAgentRows(s.per_agent[a], agent_labels[a], rows);
  }
  const size_t m = s.agents.size();
  if (m >= 1) {
    rows.push_back(Num("gt seen by no agent (fraction)", s.seen_by_none, 4));
    rows.push_back(Num("gt seen by exactly one agent (fraction)", s.seen_by_one, 4));
    if (m >= 2) {
      rows.push_back(Num(m == 2 ? std::string("gt seen by both agents (fraction)")
                                : "gt seen by all " + std::to_string(m) + " agents (fraction)",
                         s.seen_by_all, 4));
    }
    if (m > 2) {
      for (size_t k = 0; k <= m; ++k) {
        rows.push_back(
            Num("gt seen by " + std::to_string(k) + " agents (fraction)", s.seen_by_count[k], 4));
      }
    }
  }
  return rows;
}

// The classes of a data set, "car, pedestrian" (the table's header names them).
std::string ClassNames(const StatsOfDataSet& s) {
  std::vector<std::string> names;
  for (const ClassStats& c : s.classes) names.push_back(c.name);
  return Join(names);
}

// The rows of a data set: those over all classes, the number of classes, and with several
// classes each class's rows labelled "<class>: ..." (without the rows every class shares).
std::vector<Row> DataSetRows(const StatsOfDataSet& s, const std::vector<std::string>& labels) {
  std::vector<Row> rows = StatRows(s.all, labels);
  rows.push_back(Num("classes", static_cast<double>(s.classes.size()), 0));
  if (s.classes.size() < 2) return rows;
  for (const ClassStats& c : s.classes) {
    for (Row& r : StatRows(c.stats, labels)) {
      if (r.label == "sequences" || r.label == "frames" || r.label == "agents") continue;
      r.label = c.name + ": " + r.label;
      rows.push_back(std::move(r));
    }
  }
  return rows;
}

// Pairs the agents of two data sets by position: ego with ego, the i-th other agent with the
// i-th. Returns the row labels of each side; a pair of different names reads "a/b".
std::pair<std::vector<std::string>, std::vector<std::string>> PairAgentLabels(
    const std::vector<std::string>& a, const std::vector<std::string>& b) {
  std::vector<std::string> la = a, lb = b;
  const size_t a0 = !a.empty() && a[0] == "ego" ? 1 : 0;
  const size_t b0 = !b.empty() && b[0] == "ego" ? 1 : 0;
  // ego pairs with ego and keeps its name on both sides; other agents pair by index.
  for (size_t i = 0; a0 + i < a.size() && b0 + i < b.size(); ++i) {
    const std::string& na = a[a0 + i];
    const std::string& nb = b[b0 + i];
    const std::string label = na == nb ? na : na + "/" + nb;
    la[a0 + i] = label;
    lb[b0 + i] = label;
  }
  return {la, lb};
}

void PrintTable(const std::vector<std::vector<std::string>>& table, std::ostream& out) {
  std::vector<size_t> width;
  for (const auto& row : table) {
    width.resize(std::max(width.size(), row.size()), 0);
    for (size_t c = 0; c < row.size(); ++c) width[c] = std::max(width[c], row[c].size());
  }
  auto print_row = [&](const std::vector<std::string>& row) {
    std::string line;
    for (size_t c = 0; c < width.size(); ++c) {
      const std::string cell = c < row.size() ? row[c] : "";
      const std::string pad(width[c] - cell.size(), ' ');
      if (c > 0) line += " | ";
      line += c == 0 ? cell + pad : pad + cell;  // labels left, values right
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out << line << "\n";
  };
  print_row(table.front());
  std::string rule;
  for (size_t c = 0; c < width.size(); ++c) {
    rule += (c > 0 ? "-+-" : "") + std::string(width[c], '-');
  }
  out << rule << "\n";
  for (size_t r = 1; r < table.size(); ++r) print_row(table[r]);
}

void PrintSingle(const StatsOfDataSet& s, const std::string& dir, std::ostream& out) {
  out << "CDKF-Track data set statistics: " << dir << "\n";
  out << "classes: " << ClassNames(s) << "\n";
  std::vector<std::vector<std::string>> table = {{"statistic", "value"}};
  for (const Row& r : DataSetRows(s, s.all.agents)) table.push_back({r.label, Cell(r)});
  PrintTable(table, out);
  out << "(percentiles are nearest-rank; a match is a BEV centre distance <= "
      << FormatNumber(dataset::kMatchRadius, 1) << " m in the same frame)\n";
}

std::string Ratio(const Row& a, const Row& b) {
  if (a.text || b.text) return "";
  if (!std::isfinite(a.value) || !std::isfinite(b.value) || a.value == 0) return "n/a";
  return FormatNumber(b.value / a.value, 3);
}

void PrintCompare(const StatsOfDataSet& a, const std::string& dir_a, const StatsOfDataSet& b,
                  const std::string& dir_b, std::ostream& out) {
  out << "CDKF-Track data set statistics: " << dir_a << " vs " << dir_b << "\n";
  out << "classes of " << dir_a << ": " << ClassNames(a) << "\n";
  out << "classes of " << dir_b << ": " << ClassNames(b) << "\n";
  const auto [labels_a, labels_b] = PairAgentLabels(a.all.agents, b.all.agents);
  const std::vector<Row> rows_a = DataSetRows(a, labels_a);
  const std::vector<Row> rows_b = DataSetRows(b, labels_b);
  // Ordered union by label: A's rows in order, each with B's row of the same label, then the
  // rows only B has (an unpaired agent, a visibility row of a different agent count).
  std::vector<std::vector<std::string>> table = {{"statistic", dir_a, dir_b, "ratio"}};
  std::vector<bool> used(rows_b.size(), false);
  for (const Row& ra : rows_a) {
    auto it = std::find_if(rows_b.begin(), rows_b.end(),
                           [&](const Row& rb) { return rb.label == ra.label; });
    if (it == rows_b.end()) {
      table.push_back({ra.label, Cell(ra), "-", ""});
      continue;
    }
    used[static_cast<size_t>(it - rows_b.begin())] = true;
    table.push_back({ra.label, Cell(ra), Cell(*it), Ratio(ra, *it)});
  }
  for (size_t i = 0; i < rows_b.size(); ++i) {
    if (!used[i]) table.push_back({rows_b[i].label, "-", Cell(rows_b[i]), ""});
  }
  PrintTable(table, out);
  out << "(ratio = " << dir_b << " / " << dir_a
      << "; agents paired by position, ego with ego; percentiles are nearest-rank; a match is a "
         "BEV centre distance <= "
      << FormatNumber(dataset::kMatchRadius, 1) << " m in the same frame)\n";
}

nlohmann::json Number(double v) {
  if (!std::isfinite(v)) return nullptr;
  return v;
}

nlohmann::json DistributionJson(const Distribution& d, bool quartiles, bool max) {
  nlohmann::json j = {{"mean", Number(d.mean)}, {"median", Number(d.median)}};
  if (quartiles) {
    j["p25"] = Number(d.p25);
    j["p50"] = Number(d.median);
    j["p75"] = Number(d.p75);
  } else {
    j["p90"] = Number(d.p90);
  }
  if (max) j["max"] = Number(d.max);
  return j;
}

nlohmann::json StatsJson(const DatasetStats& s) {
  nlohmann::json edges = nlohmann::json::array();
  nlohmann::json fractions = nlohmann::json::array();
  for (int k = 0; k < dataset::kRangeBins; ++k) {
    edges.push_back(k * dataset::kRangeBinWidth);
    fractions.push_back(Number(s.range_histogram[static_cast<size_t>(k)]));
  }
  nlohmann::json range = DistributionJson(s.gt_range, false, true);
  range["histogram"] = {{"lower_edges_m", edges}, {"fractions", fractions}};

  nlohmann::json per_agent = nlohmann::json::array();
  for (const AgentStats& a : s.per_agent) {
    nlohmann::json score = DistributionJson(a.score, true, false);
    score["below_0_3"] = Number(a.low_score_fraction);
    per_agent.push_back({{"name", a.name},
                         {"detections", a.detections},
                         {"detections_per_frame", Number(a.detections_per_frame)},
                         {"score", score},
                         {"precision_2m", Number(a.precision_2m)},
                         {"recall_2m", Number(a.recall_2m)}});
  }
  nlohmann::json by_count = nlohmann::json::array();
  for (double f : s.seen_by_count) by_count.push_back(Number(f));

  return {{"sequences", s.sequences},
          {"frames", s.frames},
          {"agents", s.agents},
          {"gt_boxes", s.gt_boxes},
          {"gt_per_frame", DistributionJson(s.gt_per_frame, false, false)},
          {"trajectories", s.trajectories},
          {"trajectory_length", DistributionJson(s.trajectory_length, false, false)},
          {"gt_range", range},
          {"per_agent", per_agent},
          {"visibility",
           {{"none", Number(s.seen_by_none)},
            {"one", Number(s.seen_by_one)},
            {"all", Number(s.seen_by_all)},
            {"by_count", by_count}}},
          {"match_radius_m", dataset::kMatchRadius}};
}

// The JSON of a data set: where it was read from (`source`: "dir", or "labels", "seqmap" and
// "detections"), the statistics over all classes at the top level, and each class's under
// "classes" (an array in the order of ClassesOf, each with its "name").
nlohmann::json DataSetJson(const StatsOfDataSet& s, const nlohmann::json& source) {
  nlohmann::json j = source;
  j.update(StatsJson(s.all));
  j["classes"] = nlohmann::json::array();
  for (const ClassStats& c : s.classes) {
    nlohmann::json one = {{"name", c.name}};
    one.update(StatsJson(c.stats));
    j["classes"].push_back(std::move(one));
  }
  return j;
}

// A data set read and counted: its statistics, its JSON source keys and its name in tables.
struct LoadedDataSet {
  StatsOfDataSet stats;
  nlohmann::json source;
  std::string name;
};

Result<StatsOfDataSet> Compute(const Result<dataset::StatsInput>& input) {
  if (!input.ok()) return input.status();
  StatsOfDataSet s;
  CDKF_ASSIGN_OR_RETURN(s.all, dataset::ComputeStats(*input));
  CDKF_ASSIGN_OR_RETURN(s.classes, dataset::ComputeClassStats(*input));
  return s;
}

// The data set of `args`: the folder `dir` (V2V4Real layout), else --det, --labels, --seqmap.
Result<LoadedDataSet> LoadDataSet(const StatsArgs& args) {
  LoadedDataSet d;
  if (!args.dir.empty()) {
    CDKF_ASSIGN_OR_RETURN(d.stats, Compute(dataset::LoadStatsInput(args.dir)));
    d.source = {{"dir", args.dir}};
    d.name = args.dir;
    return d;
  }
  CDKF_ASSIGN_OR_RETURN(std::vector<AgentInput> agents, ParseAgents(args.det));
  dataset::StatsFiles files;
  files.seqmap = args.seqmap;
  files.label_dir = args.labels;
  nlohmann::json detections = nlohmann::json::object();
  for (const AgentInput& a : agents) {
    files.agent_names.push_back(a.name);
    files.agent_dirs.push_back(a.dir);
    detections[a.name] = a.dir;
  }
  CDKF_ASSIGN_OR_RETURN(d.stats, Compute(dataset::LoadStatsInput(files)));
  d.source = {{"labels", args.labels}, {"seqmap", args.seqmap}, {"detections", detections}};
  d.name = args.labels;
  return d;
}

}  // namespace

void RegisterStats(CLI::App& app, StatsArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "dataset-stats",
      "Statistics of a data set, over all classes and per class: a folder in the V2V4Real layout "
      "(seqmap.txt, label/, detection/<agent>/), or --labels and --seqmap with any --det as "
      "cdkf track and cdkf eval take them (KITTI)");
  cmd->add_option("dir", args.dir, "Data set folder in the V2V4Real layout");
  cmd->add_option("--det", args.det,
                  "Instead of DIR: agent detections NAME=DIR (repeatable; ego first), as cdkf "
                  "track takes them");
  cmd->add_option("--labels", args.labels,
                  "Instead of DIR: folder of KITTI tracking label files SSSS.txt");
  cmd->add_option("--seqmap", args.seqmap, "Instead of DIR: seqmap file");
  cmd->add_option("--compare", args.compare,
                  "Second data set (V2V4Real layout), printed side by side with the ratio "
                  "DIR2/DIR");
  cmd->add_flag("--json", args.json, "Print one JSON object instead of a table");
  cmd->callback([&args, &exit_code]() { exit_code = RunStats(args, std::cout, std::cerr); });
}

int RunStats(const StatsArgs& args, std::ostream& out, std::ostream& err) {
  const bool files = !args.det.empty() || !args.labels.empty() || !args.seqmap.empty();
  if (args.dir.empty() == !files) {
    err << kPrefix
        << (files ? "give either DIR (V2V4Real layout) or --labels and --seqmap (with any --det), "
                    "not both\n"
                  : "give DIR (V2V4Real layout) or --labels and --seqmap (with any --det)\n");
    return 2;
  }
  if (files && (args.labels.empty() || args.seqmap.empty())) {
    err << kPrefix << (args.labels.empty() ? "--labels" : "--seqmap")
        << " is missing: --det, --labels and --seqmap name a data set together (--labels and "
           "--seqmap required)\n";
    return 2;
  }
  Result<LoadedDataSet> a = LoadDataSet(args);
  if (!a.ok()) {
    err << kPrefix << a.status().message() << "\n";
    return 2;
  }
  std::optional<LoadedDataSet> b;
  if (!args.compare.empty()) {
    StatsArgs second;
    second.dir = args.compare;
    Result<LoadedDataSet> r = LoadDataSet(second);
    if (!r.ok()) {
      err << kPrefix << r.status().message() << "\n";
      return 2;
    }
    b = std::move(*r);
  }
  if (args.json) {
    if (b) {
      out << nlohmann::json{{"a", DataSetJson(a->stats, a->source)},
                            {"b", DataSetJson(b->stats, b->source)}}
                 .dump()
          << "\n";
    } else {
      out << DataSetJson(a->stats, a->source).dump() << "\n";
    }
    return 0;
  }
  if (b) {
    PrintCompare(a->stats, a->name, b->stats, b->name, out);
  } else {
    PrintSingle(a->stats, a->name, out);
  }
  return 0;
}

}  // namespace cdkf::client
