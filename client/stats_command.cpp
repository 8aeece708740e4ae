// cdkf dataset-stats: statistics of a data set in the V2V4Real layout, alone or side by side with
// a second one (to calibrate a synthetic scene generator against the real data).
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
using dataset::DatasetStats;
using dataset::Distribution;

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

void PrintSingle(const DatasetStats& s, const std::string& dir, std::ostream& out) {
  out << "CDKF-Track data set statistics: " << dir << "\n";
  std::vector<std::vector<std::string>> table = {{"statistic", "value"}};
  for (const Row& r : StatRows(s, s.agents)) table.push_back({r.label, Cell(r)});
  PrintTable(table, out);
  out << "(percentiles are nearest-rank; a match is a BEV centre distance <= "
      << FormatNumber(dataset::kMatchRadius, 1) << " m in the same frame)\n";
}

std::string Ratio(const Row& a, const Row& b) {
  if (a.text || b.text) return "";
  if (!std::isfinite(a.value) || !std::isfinite(b.value) || a.value == 0) return "n/a";
  return FormatNumber(b.value / a.value, 3);
}

void PrintCompare(const DatasetStats& a, const std::string& dir_a, const DatasetStats& b,
                  const std::string& dir_b, std::ostream& out) {
  out << "CDKF-Track data set statistics: " << dir_a << " vs " << dir_b << "\n";
  const auto [labels_a, labels_b] = PairAgentLabels(a.agents, b.agents);
  const std::vector<Row> rows_a = StatRows(a, labels_a);
  const std::vector<Row> rows_b = StatRows(b, labels_b);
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

nlohmann::json StatsJson(const DatasetStats& s, const std::string& dir) {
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

  return {{"dir", dir},
          {"sequences", s.sequences},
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

}  // namespace

void RegisterStats(CLI::App& app, StatsArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "dataset-stats",
      "Statistics of a data set in the V2V4Real layout (seqmap.txt, label/, detection/<agent>/)");
  cmd->add_option("dir", args.dir, "Data set folder")->required();
  cmd->add_option("--compare", args.compare,
                  "Second data set, printed side by side with the ratio DIR2/DIR");
  cmd->add_flag("--json", args.json, "Print one JSON object instead of a table");
  cmd->callback([&args, &exit_code]() { exit_code = RunStats(args, std::cout, std::cerr); });
}

int RunStats(const StatsArgs& args, std::ostream& out, std::ostream& err) {
  Result<DatasetStats> a = dataset::ComputeDatasetStats(args.dir);
  if (!a.ok()) {
    err << kPrefix << a.status().message() << "\n";
    return 2;
  }
  std::optional<DatasetStats> b;
  if (!args.compare.empty()) {
    Result<DatasetStats> r = dataset::ComputeDatasetStats(args.compare);
    if (!r.ok()) {
      err << kPrefix << r.status().message() << "\n";
      return 2;
    }
    b = std::move(*r);
  }
  if (args.json) {
    if (b) {
      out << nlohmann::json{{"a", StatsJson(*a, args.dir)}, {"b", StatsJson(*b, args.compare)}}
                 .dump()
          << "\n";
    } else {
      out << StatsJson(*a, args.dir).dump() << "\n";
    }
    return 0;
  }
  if (b) {
    PrintCompare(*a, args.dir, *b, args.compare, out);
  } else {
    PrintSingle(*a, args.dir, out);
  }
  return 0;
}

}  // namespace cdkf::client
