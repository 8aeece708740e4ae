// cdkf compare: stored runs' metrics side by side, each against the first, with a paired
// bootstrap interval per difference (dataset/paired_bootstrap.h), from cdkf-server or a database
// file (history.h); --group compares a sweep's runs, best first.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/evaluated_data.h"
#include "cdkf/dataset/paired_bootstrap.h"
#include "cdkf/eval/tracking_eval.h"
#include "commands.h"
#include "history.h"
#include "history_util.h"
#include "printable.h"
#include "service_util.h"
#include "table.h"

namespace cdkf::client {

using nlohmann::json;

namespace {

// b - a of a metric: counts as integers, percentages at two decimals; null when either is.
json Delta(const json& a, const json& b, const dataset::MetricInfo& m) {
  if (!a.is_number() || !b.is_number()) return nullptr;
  if (!m.percent) return b.get<int64_t>() - a.get<int64_t>();
  return std::round((b.get<double>() - a.get<double>()) * 100) / 100;
}

double Round2(double v) { return std::round(v * 100) / 100; }

// The headline metric of each family (AB3DMOT, CLEAR, HOTA, identity), for the line that says
// where they disagree.
constexpr const char* kFamilyHeadlines[] = {"samota", "mota", "hota", "idf1"};

constexpr const char* kRecombinationNote =
    "approximate: a resample's overall is the sequences' values weighted by their ground-truth "
    "boxes (precision by tp + fp, MOTP by tp; counts summed), not the evaluator's own "
    "combination, and the interval is centred on the stored overall difference";

// "better" / "worse" when the interval of a delta of `m` excludes 0, "~" when it does not, ""
// for a metric with no better direction, no interval or an interval [0, 0] of a delta 0 (the
// same value).
std::string Mark(const json& delta, const json& interval, const dataset::MetricInfo& m) {
  if (!delta.is_number() || !interval.is_array() || m.better == dataset::Better::kNeither) {
    return "";
  }
  const double d = delta.get<double>(), low = interval[0].get<double>(),
               high = interval[1].get<double>();
  constexpr double kEps = 1e-9;
  if (std::abs(d) < kEps && std::abs(low) < kEps && std::abs(high) < kEps) return "";
  if (low <= kEps && high >= -kEps) return "~";
  return (low > 0) == (m.better == dataset::Better::kHigher) ? "better" : "worse";
}

std::string Signed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%+.*f", decimals, v);
  std::string s = buf;
  if (s == "-0.00" || s == "-0") s = "+" + s.substr(1);
  return s;
}

// A delta without a mark ("+1.23", "-4", "n/a").
std::string SignedDelta(const json& delta, const dataset::MetricInfo& m) {
  if (!delta.is_number()) return "n/a";
  std::string s = FormatMetric(delta, m);
  if (delta.get<double>() > 0) s = "+" + s;
  return s;
}

// "+1.23 [-0.50, +2.90] ~": the delta, its interval and its mark.
std::string DeltaCell(const json& delta, const json& interval, const std::string& mark,
                      const dataset::MetricInfo& m) {
  std::string s = SignedDelta(delta, m);
  if (interval.is_array()) {
    const int decimals = m.percent ? 2 : 0;
    s += " [" + Signed(interval[0].get<double>(), decimals) + ", " +
         Signed(interval[1].get<double>(), decimals) + "]";
  }
  return mark.empty() ? s : s + " " + mark;
}

// A compared run: its summary reply and its evaluation document.
struct ComparedRun {
  protocol::SummaryReply reply;
  json evaluation;
};

// A compared run's overall block in `protocol`.
const json& OverallOf(const ComparedRun& s, const std::string& protocol) {
  return Part(Part(s.evaluation, "overall"), protocol);
}

// --group's runs (a sweep's, the tag sweep.id) that have --metric, ranked: the best first. The
// exit code: kExitOk, or a failure's after printing why.
int GroupRuns(const ServiceArgs& a, std::vector<int64_t>* ids, std::ostream& out,
              std::ostream& err) {
  int code = 0;
  std::unique_ptr<History> history = OpenHistory(a, err, "compare", &code);
  if (!history) return code;
  protocol::QueryRunsRequest q;
  q.listing = true;
  q.tags = {"sweep.id=" + a.group};
  q.where = {a.metric + " >= -1e300"};  // runs with the metric only: evaluated ones
  const dataset::MetricInfo* m = dataset::FindMetric(a.metric);
  q.sort = a.metric + (m != nullptr && m->better == dataset::Better::kLower ? "" : ":desc");
  Result<protocol::QueryRunsReply> group = history->Runs(q);
  if (!group.ok()) return Fail(err, "compare", group.status());
  for (const storage::RunRow& r : group->runs) ids->push_back(r.id);
  if (ids->size() < 2) {
    err << "cdkf compare: group " << Printable(a.group, 64) << " has " << ids->size()
        << " evaluated run" << (ids->size() == 1 ? "" : "s")
        << " (cdkf runs --group lists them); a comparison needs two\n";
    return kExitUsage;
  }
  if (!a.json) {
    out << "group " << Printable(a.group, 64) << ": " << ids->size() << " runs ranked by "
        << a.metric << ", each against the best (run " << ids->front() << ")\n";
  }
  return kExitOk;
}

// The summaries of the runs, each with metrics. The exit code: kExitOk, or a failure's after
// printing why.
int FetchCompared(History& history, const std::vector<int64_t>& ids, std::vector<ComparedRun>* runs,
                  std::ostream& err) {
  for (int64_t id : ids) {
    Result<protocol::SummaryReply> reply = history.Summary(id);
    if (!reply.ok()) return Fail(err, "compare", reply.status());
    ComparedRun s{std::move(*reply), nullptr};
    s.evaluation = protocol::SummaryEvaluation(s.reply);
    if (const std::string why = NoMetrics(s.evaluation); !why.empty()) {
      err << "cdkf compare: run " << id << " has no metrics to compare (" << why << ")\n";
      return kExitUsage;
    }
    s.reply.run.info.config_json.clear();  // not compared
    runs->push_back(std::move(s));
  }
  return kExitOk;
}

// How the runs' evaluated data differ from the first's (dataset::DataDifferences, the check
// cdkf gate makes of a baseline): the "data" differences of --json and a line per run.
struct DataDifferences {
  json differences = json::array();
  std::vector<std::string> lines;  // "run 1 vs run 8: ..."
};

// The differences of the runs' data from the first's; nullopt after printing the first one
// unless --allow-different-data: different data is refused before anything is printed.
std::optional<DataDifferences> CheckSameData(const ServiceArgs& a, const std::vector<int64_t>& ids,
                                             const std::vector<ComparedRun>& runs,
                                             std::ostream& err) {
  auto data_of = [](const ComparedRun& s) {
    return dataset::EvaluatedOfStored(s.evaluation, s.reply.run.info.protocol, s.reply.run.frames);
  };
  const dataset::EvaluatedData base_data = data_of(runs.front());
  DataDifferences result;
  for (size_t i = 1; i < runs.size(); ++i) {
    const std::string a_name = "run " + std::to_string(ids[0]);
    const std::string b_name = "run " + std::to_string(ids[i]);
    const std::vector<std::string> d =
        dataset::DataDifferences(base_data, data_of(runs[i]), a_name, b_name);
    if (d.empty()) continue;
    result.differences.push_back({{"run", ids[i]}, {"differences", d}});
    result.lines.push_back(a_name + " vs " + b_name + ": " + dataset::JoinDifferences(d));
    if (!a.allow_different_data) {
      err << "cdkf compare: " << a_name << " and " << b_name << " evaluated different data ("
          << a_name << " vs " << b_name << ": " << dataset::JoinDifferences(d)
          << "): not comparable; compare runs of the same data, or give "
             "--allow-different-data to compare anyway\n";
      return std::nullopt;
    }
  }
  return result;
}

// The bootstrap's pairing: the baseline's sequences, and the resamples of them.
struct Pairing {
  std::vector<std::string> sequences;
  std::vector<std::vector<int>> resamples;
  // A run is paired when it has exactly the baseline's sequences.
  bool Paired(const ComparedRun& s) const {
    const json& per = Part(s.evaluation, "per_sequence");
    if (per.size() != sequences.size()) return false;
    for (const std::string& name : sequences)
      if (!per.contains(name)) return false;
    return !sequences.empty();
  }
};

// The delta, interval and mark of each metric of run `s` against `base` in protocol `p`, and
// the families' verdicts (which headline metrics say better, worse, ~, and whether they
// disagree), into entry[...][p].
void CompareInProtocol(const ComparedRun& base, const ComparedRun& s, bool pair, const char* p,
                       const Pairing& pairing, const dataset::BootstrapOptions& boot, json* entry) {
  json d = json::object(), in = json::object(), mk = json::object();
  for (const dataset::MetricInfo& m : dataset::kSummaryMetrics) {
    const json va = OverallOf(base, p).value(m.key, json(nullptr));
    const json vb = OverallOf(s, p).value(m.key, json(nullptr));
    d[m.key] = Delta(va, vb, m);
    in[m.key] = nullptr;
    if (pair && va.is_number() && vb.is_number()) {
      const dataset::Recombination r = dataset::RecombinationOf(m);
      const json& per_a = Part(base.evaluation, "per_sequence");
      const json& per_b = Part(s.evaluation, "per_sequence");
      Result<dataset::DeltaInterval> ci = dataset::PairedBootstrap(
          dataset::SequenceValuesOf(per_a, pairing.sequences, p, m),
          dataset::SequenceValuesOf(per_b, pairing.sequences, p, m), r.combine, pairing.resamples,
          boot.confidence, vb.get<double>() - va.get<double>());
      if (ci.ok()) in[m.key] = {Round2(ci->low), Round2(ci->high)};
    }
    mk[m.key] = Mark(d[m.key], in[m.key], m);
  }
  json families = {
      {"better", json::array()}, {"worse", json::array()}, {"within_noise", json::array()}};
  for (const char* key : kFamilyHeadlines) {
    const std::string mark = mk[key].get<std::string>();
    const char* label = dataset::FindMetric(key)->label;
    if (mark == "better") families["better"].push_back(label);
    if (mark == "worse") families["worse"].push_back(label);
    if (mark == "~") families["within_noise"].push_back(label);
  }
  families["disagree"] = !families["better"].empty() && !families["worse"].empty();
  (*entry)["delta"][p] = std::move(d);
  (*entry)["interval"][p] = std::move(in);
  (*entry)["mark"][p] = std::move(mk);
  (*entry)["families"][p] = std::move(families);
}

// The comparison (what --json prints): each run with its overall metrics, per sequence, its
// deltas from the first run, their intervals and marks, and the families' verdicts; the
// bootstrap and the data check.
json Comparison(const ServiceArgs& a, const std::vector<int64_t>& ids,
                const std::vector<ComparedRun>& runs, const Pairing& pairing,
                const dataset::BootstrapOptions& boot, const DataDifferences& data) {
  json result = {{"baseline", ids.front()}, {"runs", json::array()}};
  for (const ComparedRun& s : runs) {
    const bool pair = pairing.Paired(s);
    json entry = {{"run", ReplyJson(s.reply)["run"]},
                  {"evaluation", s.evaluation},
                  {"delta", json::object()},
                  {"interval", json::object()},
                  {"mark", json::object()},
                  {"families", json::object()},
                  {"paired", pair}};
    for (eval::Protocol protocol : eval::kReportedProtocols) {
      CompareInProtocol(runs.front(), s, pair, eval::ProtocolName(protocol), pairing, boot, &entry);
    }
    result["runs"].push_back(std::move(entry));
  }
  result["bootstrap"] = {{"resamples", boot.resamples},
                         {"seed", boot.seed},
                         {"confidence", boot.confidence},
                         {"sequences", pairing.sequences.size()},
                         {"recombination", kRecombinationNote}};
  result["data"] = {{"same", data.differences.empty()},
                    {"allowed", a.allow_different_data},
                    {"differences", data.differences}};
  return result;
}

// The lines above the tables: the runs, how the intervals are drawn, which runs are unpaired.
void PrintCompareHeader(const std::vector<int64_t>& ids, const std::vector<ComparedRun>& runs,
                        const json& result, const Pairing& pairing,
                        const dataset::BootstrapOptions& boot, const char* confidence,
                        std::ostream& out) {
  for (size_t i = 0; i < runs.size(); ++i) {
    out << (i == 0 ? "baseline " : "         ") << RunLabel(runs[i].reply.run) << " ("
        << Printable(runs[i].reply.run.info.preset, 64) << ")\n";
  }
  const size_t n = pairing.sequences.size();
  out << "intervals: " << confidence << " paired bootstrap over the " << n << " sequences ("
      << boot.resamples << " resamples, seed " << boot.seed
      << "); better / worse only where the interval excludes 0, else ~\n"
      << "  " << kRecombinationNote << "\n";
  if (n < 10) {
    out << "  only " << n << " sequences: few distinct resamples, so the intervals are coarse\n";
  }
  for (size_t i = 1; i < runs.size(); ++i) {
    if (!result["runs"][i]["paired"].get<bool>()) {
      out << "  run " << ids[i] << ": no intervals and no marks: its sequences are not run "
          << ids[0] << "'s\n";
    }
  }
}

// Under --allow-different-data every table says that it compares different data.
void PrintDifferentData(const ServiceArgs& a, const DataDifferences& data, std::ostream& out,
                        std::ostream& err) {
  for (const std::string& line : data.lines)
    (a.csv ? err : out) << "DIFFERENT DATA (--allow-different-data): " << line << "\n";
}

// The table of protocol `p`: each metric of each run, and each run's delta from the first with
// its interval and mark.
Table CompareTable(const std::vector<int64_t>& ids, const std::vector<ComparedRun>& runs,
                   const json& result, const char* p, const char* confidence) {
  std::vector<Table::Column> columns = {{"protocol", true}, {"metric", true}};
  columns.push_back({"run " + std::to_string(ids[0])});
  for (size_t i = 1; i < ids.size(); ++i) {
    columns.push_back({"run " + std::to_string(ids[i])});
    columns.push_back({"vs " + std::to_string(ids[0]) + " [" + confidence + " interval]", true});
  }
  Table t(columns);
  for (const dataset::MetricInfo& m : dataset::kSummaryMetrics) {
    std::vector<std::string> row = {p, m.label};
    for (size_t i = 0; i < runs.size(); ++i) {
      row.push_back(FormatMetric(OverallOf(runs[i], p).value(m.key, json(nullptr)), m));
      if (i == 0) continue;
      const json& r = result["runs"][i];
      row.push_back(DeltaCell(r["delta"][p][m.key], r["interval"][p][m.key],
                              r["mark"][p][m.key].get<std::string>(), m));
    }
    t.Add(std::move(row));
  }
  return t;
}

// The runs whose metric families disagree in protocol `p` (some headline says better, another
// worse).
void PrintDisagreements(const std::vector<int64_t>& ids, const json& result, const char* p,
                        std::ostream& out) {
  auto names = [](const json& list) {
    std::string s;
    for (size_t k = 0; k < list.size(); ++k)
      s += (k == 0 ? "" : k + 1 == list.size() ? " and " : ", ") + list[k].get<std::string>();
    return s;
  };
  for (size_t i = 1; i < result["runs"].size(); ++i) {
    const json& f = result["runs"][i]["families"][p];
    if (!f["disagree"].get<bool>()) continue;
    out << "metric families disagree, run " << ids[i] << " vs " << ids[0] << " (" << p
        << "): " << names(f["better"]) << (f["better"].size() > 1 ? " say" : " says") << " better; "
        << names(f["worse"]) << (f["worse"].size() > 1 ? " say" : " says") << " worse";
    if (!f["within_noise"].empty()) out << "; " << names(f["within_noise"]) << ": ~";
    out << "\n";
  }
}

// --per-sequence: --metric of each sequence, run by run, with each run's delta from the first,
// a table per protocol.
void PrintPerSequence(const ServiceArgs& a, const std::vector<int64_t>& ids,
                      const std::vector<ComparedRun>& runs, const DataDifferences& data,
                      std::ostream& out, std::ostream& err) {
  const dataset::MetricInfo& m = *dataset::FindMetric(a.metric);
  std::set<std::string> names;
  for (const ComparedRun& s : runs)
    for (const auto& [name, v] : Part(s.evaluation, "per_sequence").items()) names.insert(name);
  for (eval::Protocol protocol : eval::kReportedProtocols) {
    const char* p = eval::ProtocolName(protocol);
    std::vector<Table::Column> columns = {{"protocol", true}, {"sequence", true}};
    columns.push_back({"run " + std::to_string(ids[0])});
    for (size_t i = 1; i < ids.size(); ++i) {
      columns.push_back({"run " + std::to_string(ids[i])});
      columns.push_back({"vs " + std::to_string(ids[0]), true});
    }
    Table t(columns);
    for (const std::string& seq : names) {
      std::vector<std::string> row = {p, Printable(seq, 64)};
      auto value = [&](size_t i) {
        return Part(Part(Part(runs[i].evaluation, "per_sequence"), seq), p)
            .value(m.key, json(nullptr));
      };
      for (size_t i = 0; i < runs.size(); ++i) {
        row.push_back(FormatMetric(value(i), m));
        if (i > 0) row.push_back(SignedDelta(Delta(value(0), value(i), m), m));
      }
      t.Add(std::move(row));
    }
    if (!a.csv) {
      out << "\n" << m.label << " per sequence (one sequence each: no interval, no mark)\n";
    }
    PrintDifferentData(a, data, out, err);
    t.Print(out, a.csv);
  }
}

}  // namespace

// The runs (given, or --group's ranked), their summaries, the data check, the paired bootstrap
// of each difference, then the comparison as JSON, or its tables: a header, a table per
// protocol with the families' disagreements, and with --per-sequence one metric per sequence.
int RunCompare(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  std::vector<int64_t> ids = a.run_ids;
  if (ids.empty() && a.run_id != 0 && a.run_b != 0) ids = {a.run_id, a.run_b};  // in-process
  if (!a.group.empty() && !ids.empty()) {
    err << "cdkf compare: give runs or --group, not both\n";
    return kExitUsage;
  }
  if (!a.group.empty()) {
    if (int code = GroupRuns(a, &ids, out, err); code != kExitOk) return code;
  }
  if (ids.size() < 2) {
    err << "cdkf compare: give two or more runs, or --group\n";
    return kExitUsage;
  }
  dataset::BootstrapOptions boot;
  boot.resamples = a.bootstrap;
  boot.seed = a.bootstrap_seed;
  boot.confidence = a.confidence;
  if (Status st = dataset::CheckBootstrapOptions(boot); !st.ok()) {
    err << "cdkf compare: " << st.message() << "\n";
    return kExitUsage;
  }
  int code = 0;
  std::unique_ptr<History> history = OpenHistory(a, err, "compare", &code);
  if (!history) return code;
  std::vector<ComparedRun> runs;
  if ((code = FetchCompared(*history, ids, &runs, err)) != kExitOk) return code;
  const std::optional<DataDifferences> data = CheckSameData(a, ids, runs, err);
  if (!data) return kExitUsage;
  Pairing pairing;
  for (const auto& [name, v] : Part(runs.front().evaluation, "per_sequence").items())
    pairing.sequences.push_back(name);
  pairing.resamples = dataset::DrawResamples(pairing.sequences.size(), boot);
  const json result = Comparison(a, ids, runs, pairing, boot, *data);
  if (a.json) {
    out << result.dump() << "\n";
    return kExitOk;
  }
  char confidence[16];
  std::snprintf(confidence, sizeof confidence, "%g%%", boot.confidence * 100);
  if (!a.csv) PrintCompareHeader(ids, runs, result, pairing, boot, confidence, out);
  for (eval::Protocol protocol : eval::kReportedProtocols) {
    const char* p = eval::ProtocolName(protocol);
    const Table t = CompareTable(ids, runs, result, p, confidence);
    if (!a.csv) out << "\n";
    PrintDifferentData(a, *data, out, err);
    t.Print(out, a.csv);
    if (!a.csv) PrintDisagreements(ids, result, p, out);
  }
  if (a.per_sequence) PrintPerSequence(a, ids, runs, *data, out, err);
  return kExitOk;
}

// cdkf compare: the runs (or a sweep's group), the bootstrap and the data check.
void RegisterCompare(CLI::App& app, ServiceArgs& a, int& exit_code) {
  CLI::App* compare = app.add_subcommand(
      "compare",
      "Runs' metrics side by side, each against the first, with a paired-bootstrap "
      "interval per difference: better / worse only where it excludes 0, else ~");
  compare->add_option("runs", a.run_ids, "Run ids, two or more; the first is the baseline")
      ->expected(0, 64)
      ->check(CLI::PositiveNumber);
  compare->add_option("--group", a.group,
                      "Instead of runs: a sweep's runs (its id, the tag sweep.id), ranked by "
                      "--metric, each against the best");
  compare->add_flag("--per-sequence", a.per_sequence,
                    "Also one metric (--metric) of each sequence, run by run");
  compare->add_option("--metric", a.metric, "The metric of --per-sequence and of --group's rank")
      ->check([](const std::string& v) {
        return dataset::FindMetric(v) != nullptr
                   ? std::string()
                   : "unknown metric '" + v + "' (one of " + dataset::MetricList() + ")";
      });
  compare
      ->add_option("--bootstrap", a.bootstrap,
                   "Resamples of the sequences for the intervals (paired bootstrap)")
      ->check(CLI::Range(1, dataset::kMaxResamples));
  compare->add_option("--seed", a.bootstrap_seed,
                      "Seed of the resamples (the same seed, the "
                      "same intervals)");
  compare->add_option("--confidence", a.confidence, "Coverage of the intervals, in (0, 1)");
  compare->add_flag("--allow-different-data", a.allow_different_data,
                    "Compare runs whose evaluated data differ (sequences, frames, ground-truth "
                    "boxes per sequence, classes, protocol or IoU), saying so above every "
                    "table; without it that exits 2 naming the difference");
  compare->add_flag("--csv", a.csv, "Print CSV instead of tables");
  AddHistoryOptions(compare, a, true);
  compare->callback([&] { exit_code = RunCompare(a, std::cout, std::cerr); });
}

}  // namespace cdkf::client
