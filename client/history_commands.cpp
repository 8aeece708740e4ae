// cdkf runs / summary / show / tracks / export (read a run's history from cdkf-server
// or, with --db FILE, from a database file: client/history.h) and cdkf tag / delete (change it,
// on the server); cdkf compare is compare_command.cpp.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <variant>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/protocol/run_query.h"
#include "commands.h"
#include "credentials.h"
#include "history.h"
#include "history_util.h"
#include "iso_time.h"
#include "printable.h"
#include "rpc.h"
#include "service_util.h"
#include "table.h"

namespace cdkf::client {

using nlohmann::json;

const json& Part(const json& j, const std::string& key) {
  static const json kNone = json::object();
  if (!j.is_object()) return kNone;
  const auto it = j.find(key);
  return it != j.end() && it->is_object() ? *it : kNone;
}

std::string NoMetrics(const json& evaluation) {
  if (evaluation.is_null()) return "no evaluation yet";
  for (const char* k : {"aborted", "abandoned", "error"}) {
    if (evaluation.is_object() && evaluation.contains(k) && evaluation[k].is_string()) {
      return std::string("the run ") + (std::string(k) == "error" ? "failed" : k) + ": " +
             Printable(evaluation[k].get<std::string>(), 1024);
    }
  }
  if (std::string why; NotEvaluated(evaluation, &why)) return "not evaluated: " + why;
  return "";
}

std::string RunLabel(const storage::RunRow& run) {
  return "run " + std::to_string(run.id) + " '" + Printable(run.info.name) + "'";
}

void AddHistoryOptions(CLI::App* cmd, ServiceArgs& a, bool reads) {
  AddServiceOptions(cmd, a);
  if (reads) AddDbOption(cmd, a);
}

namespace {

const std::map<std::string, std::variant<double, std::string>> kNoValues;

// The array under `key` of `j`; an empty one for anything else.
const json& Items(const json& j, const std::string& key) {
  static const json kNone = json::array();
  if (!j.is_object()) return kNone;
  const auto it = j.find(key);
  return it != j.end() && it->is_array() ? *it : kNone;
}

// A run's stored agents record: an array whatever the store holds ("[]" before runs recorded
// them).
json StoredAgents(const storage::RunRow& r) {
  json agents = dataset::ParseJsonOrDiscarded(r.info.agents_json);
  return agents.is_array() ? agents : json::array();
}

// The metrics table of a run's evaluation: a row per (scope, protocol), the overall first, then
// each sequence when `per_sequence`.
void PrintMetricsTable(const json& evaluation, bool per_sequence, bool csv, std::ostream& out) {
  std::vector<Table::Column> columns = {{"scope", true}, {"protocol", true}};
  for (const Table::Column& c : MetricColumns()) columns.push_back(c);
  Table t(columns);
  auto rows = [&](const std::string& scope, const json& block) {
    for (eval::Protocol protocol : eval::kReportedProtocols) {
      const char* p = eval::ProtocolName(protocol);
      if (!block.contains(p)) continue;
      std::vector<std::string> cells = {Printable(scope, 64), p};
      for (std::string& c : MetricCells(Part(block, p))) cells.push_back(std::move(c));
      t.Add(std::move(cells));
    }
  };
  rows("overall", Part(evaluation, "overall"));
  if (per_sequence) {
    for (const auto& [name, block] : Part(evaluation, "per_sequence").items()) rows(name, block);
  }
  t.Print(out, csv);
}

}  // namespace

void PrintEvaluation(const json& e, bool per_sequence, bool csv, std::ostream& out) {
  if (const std::string why = NoMetrics(e); !why.empty()) {
    out << (e.is_null() ? "(" + why + ")" : why) << "\n";
    return;
  }
  PrintMetricsTable(e, per_sequence, csv, out);
  if (!csv && e.contains("not_evaluated_sequences") && e["not_evaluated_sequences"].is_array() &&
      !e["not_evaluated_sequences"].empty()) {
    std::string names;
    for (const json& n : e["not_evaluated_sequences"])
      names += (names.empty() ? "" : ", ") + Printable(n.is_string() ? n.get<std::string>() : "");
    out << "not evaluated (no ground truth): sequences " << names << "\n";
  }
  // An evaluation stored before the server computed TrackEval's metrics has none of them.
  bool has_hota = false;
  for (const auto& [protocol, block] : Part(e, "overall").items())
    has_hota = has_hota || (block.is_object() && block.contains("hota"));
  if (!csv && !has_hota) {
    out << "no HOTA, DetA, AssA, LocA or IDF1: evaluated before cdkf-server computed them "
           "(n/a until the run is evaluated again)\n";
  }
}

namespace {

// cdkf runs: the filters, the order, the page and the columns of the listing.
void RegisterRuns(CLI::App& app, ServiceArgs& a, int& exit_code) {
  CLI::App* runs = app.add_subcommand(
      "runs",
      "List stored runs: filter by name, preset, status, time, data set, tag, metric or "
      "configuration; sort; page");
  runs->add_option("--name", a.name, "Keep runs whose name contains this");
  runs->add_option("--preset", a.preset_filter, "Keep runs of this preset");
  runs->add_option("--since", a.since,
                   "Keep runs created at or after this ISO-8601 date or time (2026-12-20, "
                   "2026-12-20T14:30, ...Z or +01:00; without a zone: UTC)")
      ->check([](const std::string& v) {
        Result<std::string> t = ParseIsoTime(v);
        return t.ok() ? std::string() : t.status().message();
      })
      ->transform([](std::string v) {
        Result<std::string> t = ParseIsoTime(v);
        return t.ok() ? *t : v;
      });
  runs->add_option("--status", a.status_filter, "Keep runs in this status")
      ->check(CLI::IsMember({"running", "complete", "failed", "interrupted"}));
  runs->add_option("--dataset", a.dataset_filter, "Keep runs whose data set contains this");
  runs->add_option("--tag", a.tags, "Keep runs with this tag: KEY or KEY=VALUE (repeatable)")
      ->check([](const std::string& v) {
        auto t = protocol::ParseTagFilter(v);
        return t.ok() ? std::string() : t.status().message();
      });
  runs->add_option("--group", a.group, "Keep a sweep's runs: its id (the tag sweep.id)");
  runs->add_option("--where", a.where,
                   "Keep runs where KEY OP VALUE holds (repeatable), OP one of >= <= > < == !=; "
                   "KEY a metric (samota ... in the run's protocol, 3d.samota), id frames iou "
                   "name preset dataset status created protocol note, tag.KEY or config.PATH; "
                   "e.g. 'samota>=80'")
      ->check([](const std::string& v) {
        auto c = protocol::ParseRunCondition(v);
        return c.ok() ? std::string() : c.status().message();
      });
  runs->add_option("--sort", a.sort, "Sort by KEY (as --where), KEY:desc for descending")
      ->check([](const std::string& v) {
        auto s = protocol::ParseRunSort(v);
        return s.ok() ? std::string() : s.status().message();
      });
  runs->add_option("--limit", a.limit, "At most this many runs (0: all)")
      ->check(CLI::NonNegativeNumber);
  runs->add_option("--offset", a.offset, "Skip this many first (the next page)")
      ->check(CLI::NonNegativeNumber);
  runs->add_option("--columns", a.columns,
                   "The table's columns, KEY,... (any KEY of --where, or tags); default id, "
                   "status, preset, frames, samota, mota, hota, created, name, tags")
      ->delimiter(',')
      ->check([](const std::string& v) {
        auto c = protocol::ParseRunColumn(v);
        return c.ok() ? std::string() : c.status().message();
      });
  runs->add_flag("--csv", a.csv, "Print CSV instead of a table");
  AddHistoryOptions(runs, a, true);
  runs->callback([&] { exit_code = RunRuns(a, std::cout, std::cerr); });
}

// cdkf summary and show: a run's evaluation, and its whole record.
void RegisterSummaryAndShow(CLI::App& app, ServiceArgs& a, int& exit_code) {
  CLI::App* summary = app.add_subcommand("summary", "A run's evaluation summary");
  summary->add_option("run", a.run_id, "Run id")->required()->check(CLI::PositiveNumber);
  summary->add_flag("--per-sequence", a.per_sequence, "Also each sequence's metrics (one table)");
  summary->add_flag("--csv", a.csv, "Print the metrics table as CSV");
  AddHistoryOptions(summary, a, true);
  summary->callback([&] { exit_code = RunSummary(a, std::cout, std::cerr); });

  CLI::App* show = app.add_subcommand(
      "show",
      "A run's whole record: configuration, data set, the server's and the client's "
      "builds, the source under test, the weights' SHA-256, tags, note and metrics");
  show->add_option("run", a.run_id, "Run id")->required()->check(CLI::PositiveNumber);
  AddHistoryOptions(show, a, true);
  show->callback([&] { exit_code = RunShow(a, std::cout, std::cerr); });
}

// cdkf tracks and export: a run's tracks, as a table or as result files.
void RegisterTracksAndExport(CLI::App& app, ServiceArgs& a, int& exit_code) {
  CLI::App* tracks = app.add_subcommand("tracks", "A run's tracks of one sequence");
  tracks->add_option("run", a.run_id, "Run id")->required()->check(CLI::PositiveNumber);
  tracks->add_option("--sequence", a.sequence, "Sequence name")->required();
  tracks->add_option("--frame", a.frame, "Only this frame");
  tracks->add_flag("--csv", a.csv, "Print CSV instead of a table");
  AddHistoryOptions(tracks, a, true);
  tracks->callback([&] { exit_code = RunTracks(a, std::cout, std::cerr); });

  CLI::App* exp = app.add_subcommand(
      "export", "Write a run's tracks as AB3DMOT/KITTI result files, as cdkf track writes them");
  exp->add_option("run", a.run_id, "Run id")->required()->check(CLI::PositiveNumber);
  exp->add_option("--out", a.out_dir, "Output folder (SSSS.txt per sequence)")->required();
  AddHistoryOptions(exp, a, true);
  exp->callback([&] { exit_code = RunExport(a, std::cout, std::cerr); });
}

// cdkf tag and delete: changes, on the server only.
void RegisterRunChanges(CLI::App& app, ServiceArgs& a, int& exit_code) {
  CLI::App* tag =
      app.add_subcommand("tag", "Set or remove a run's tags and note (a run this user submitted)");
  tag->add_option("run", a.run_id, "Run id")->required()->check(CLI::PositiveNumber);
  tag->add_option("tags", a.tags, "Tags KEY=VALUE to set (KEY= for an empty value)");
  tag->add_option("--remove", a.remove_tags, "Remove this tag (repeatable)");
  CLI::Option* note = tag->add_option("--note", a.note, "Replace the run's note ('' clears it)");
  AddHistoryOptions(tag, a, false);
  tag->callback([&, note] {
    a.note_given = note->count() > 0;
    exit_code = RunTag(a, std::cout, std::cerr);
  });

  CLI::App* del = app.add_subcommand(
      "delete",
      "Delete a run that is not running, with its frames, tracks and evaluation (a run "
      "this user submitted)");
  del->add_option("run", a.run_id, "Run id")->required()->check(CLI::PositiveNumber);
  AddHistoryOptions(del, a, false);
  del->callback([&] { exit_code = RunDelete(a, std::cout, std::cerr); });
}

}  // namespace

void RegisterHistory(CLI::App& app, ServiceArgs& a, int& exit_code) {
  RegisterRuns(app, a, exit_code);
  RegisterSummaryAndShow(app, a, exit_code);
  RegisterCompare(app, a, exit_code);
  RegisterTracksAndExport(app, a, exit_code);
  RegisterRunChanges(app, a, exit_code);
}

Result<std::map<std::string, std::string>> ParseTagAssignments(
    const std::vector<std::string>& specs) {
  std::map<std::string, std::string> tags;
  for (const std::string& s : specs) {
    const size_t eq = s.find('=');
    if (eq == std::string::npos) {
      return Status::InvalidArgument("tag '" + s + "': expected KEY=VALUE");
    }
    const std::string key = s.substr(0, eq), value = s.substr(eq + 1);
    CDKF_RETURN_IF_ERROR(storage::ValidateTag(key, value, "--tag"));
    if (tags.count(key) != 0) {
      return Status::InvalidArgument("--tag: tag " + key + " is given twice");
    }
    tags[key] = value;
  }
  return tags;
}

namespace {

// The query of the options (a listing, with the reply's column values for q.columns).
Result<protocol::QueryRunsRequest> RunsQuery(const ServiceArgs& a) {
  protocol::QueryRunsRequest q;
  q.name = a.name;
  q.preset = a.preset_filter;
  q.status = a.status_filter;
  q.listing = true;
  q.since = a.since;
  q.dataset = a.dataset_filter;
  q.tags = a.tags;
  if (!a.group.empty()) q.tags.push_back("sweep.id=" + a.group);
  q.where = a.where;
  q.sort = a.sort;
  q.limit = a.limit;
  q.offset = a.offset;
  for (const std::string& c : a.columns) {
    CDKF_ASSIGN_OR_RETURN(std::string key, protocol::ParseRunColumn(c));
    q.columns.push_back(key);
  }
  return q;
}

// The metric a PROTOCOL.METRIC column names, null for another key (tag.KEY, config.PATH) or
// one without a dot.
const dataset::MetricInfo* MetricOfColumn(const std::string& k, size_t dot) {
  return k.compare(0, dot, "tag") == 0 || k.compare(0, dot, "config") == 0
             ? nullptr
             : dataset::FindMetric(k.substr(dot + 1));
}

// The table's headings of the columns `keys`. A headline metric is in each run's own protocol:
// the heading names it when the runs share one.
std::vector<Table::Column> RunsHeadings(const std::vector<std::string>& keys,
                                        const std::set<std::string>& protocols) {
  const std::string own = protocols.size() == 1 ? " (" + Printable(*protocols.begin(), 16) + ")"
                          : protocols.empty()   ? std::string()
                                                : std::string(" (run's protocol)");
  std::vector<Table::Column> headings;
  for (const std::string& k : keys) {
    const size_t dot = k.find('.');
    const dataset::MetricInfo* metric = dataset::FindMetric(k);
    const dataset::MetricInfo* other =
        dot == std::string::npos || metric != nullptr ? nullptr : MetricOfColumn(k, dot);
    if (metric != nullptr) {
      headings.push_back({metric->label + own});
    } else if (other != nullptr) {
      headings.push_back({other->label + (" (" + k.substr(0, dot) + ")")});
    } else {
      const bool number = k == "id" || k == "frames" || k == "iou";
      headings.push_back({Printable(k, 128), !number});
    }
  }
  return headings;
}

// A metric's value as the tables print it (a count as an integer).
std::string FormatValue(double v, const dataset::MetricInfo& info) {
  return FormatMetric(info.percent ? json(v) : json(static_cast<int64_t>(std::llround(v))), info);
}

// The cell of a run's field `k` (id ... tags); nullopt for a key that is not one.
std::optional<std::string> FieldCell(const storage::RunRow& r, const std::string& k) {
  // Names, tags and configuration values are the users' text: printed escaped, so that one
  // cannot clear the screen or forge rows (client/printable.h).
  if (k == "id") return std::to_string(r.id);
  if (k == "status") return std::string(storage::RunStatusName(r.status));
  if (k == "preset") return Printable(r.info.preset, 64);
  if (k == "frames") return std::to_string(r.frames);
  if (k == "created") return Printable(r.created, 32);
  if (k == "name") return Printable(r.info.name);
  if (k == "dataset") return Printable(r.info.dataset, 256);
  if (k == "protocol") return Printable(r.info.protocol, 16);
  if (k == "note") return Printable(r.info.note, 256);
  if (k == "iou") return json(r.info.iou).dump();
  if (k == "tags") {
    std::string tags;
    for (const auto& [tk, tv] : r.info.tags) tags += (tags.empty() ? "" : " ") + tk + "=" + tv;
    return Printable(tags, 512);
  }
  return std::nullopt;
}

// The cell of a column value of the reply (PROTOCOL.METRIC, tag.KEY, config.PATH), "-" for none.
std::string ColumnCell(const std::map<std::string, std::variant<double, std::string>>& values,
                       const std::string& k) {
  const auto it = values.find(k);
  if (it == values.end()) return "-";
  const dataset::MetricInfo* other = MetricOfColumn(k, k.find('.'));
  if (const double* d = std::get_if<double>(&it->second)) {
    // A configuration's integer (max_age 2) comes as a number: printed as an integer.
    const bool integral = std::abs(*d) < 1e15 && *d == std::trunc(*d);
    return other != nullptr ? FormatValue(*d, *other)
           : integral       ? std::to_string(static_cast<int64_t>(*d))
                            : json(*d).dump();
  }
  return Printable(std::get<std::string>(it->second), 256);
}

// The listing's row of run `i`: its fields, its headline metrics, the other columns' values.
std::vector<std::string> RunsRow(const protocol::QueryRunsReply& reply, size_t i,
                                 const std::vector<std::string>& keys) {
  const storage::RunRow& r = reply.runs[i];
  const std::map<std::string, double>& m = reply.metrics[i];
  std::vector<std::string> cells;
  for (const std::string& k : keys) {
    if (std::optional<std::string> field = FieldCell(r, k)) {
      cells.push_back(std::move(*field));
    } else if (const dataset::MetricInfo* metric = dataset::FindMetric(k)) {
      const auto it = m.find(k);
      cells.push_back(it == m.end() ? std::string("-") : FormatValue(it->second, *metric));
    } else {
      cells.push_back(ColumnCell(i < reply.columns.size() ? reply.columns[i] : kNoValues, k));
    }
  }
  return cells;
}

// The columns: as --columns gives them, else the run's fields and its headline metrics, which
// come with every listing (also from a server of an earlier version); the other keys
// (PROTOCOL.METRIC, tag.KEY, config.PATH) are the reply's column values (q.columns).
std::vector<std::string> RunsKeys(const protocol::QueryRunsRequest& q,
                                  const std::set<std::string>& protocols) {
  std::vector<std::string> keys = q.columns;
  if (keys.empty()) {
    keys = {"id", "status", "preset", "frames"};
    if (protocols.size() > 1) keys.push_back("protocol");  // the headline metrics differ
    keys.insert(keys.end(), {"samota", "mota", "hota", "created", "name", "tags"});
  }
  return keys;
}

// Which runs of how many the page shows, and the option of the next page, when it is not all.
void PrintPageNote(const protocol::QueryRunsReply& reply, std::ostream& err) {
  const int64_t shown = static_cast<int64_t>(reply.runs.size());
  if (shown >= reply.total) return;
  err << "cdkf runs: runs " << (shown == 0 ? 0 : reply.offset + 1) << "-" << reply.offset + shown
      << " of " << reply.total;
  if (reply.offset + shown < reply.total) {
    err << "; the next page: --offset " << reply.offset + shown;
  }
  err << "\n";
}

}  // namespace

int RunRuns(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<History> history = OpenHistory(a, err, "runs", &code);
  if (!history) return code;
  // The columns are checked here too: in-process callers skip CLI11.
  Result<protocol::QueryRunsRequest> q = RunsQuery(a);
  if (!q.ok()) return Fail(err, "runs", q.status());
  Result<protocol::QueryRunsReply> reply = history->Runs(*q);
  if (!reply.ok()) return Fail(err, "runs", reply.status());
  if (a.json) {
    out << ReplyJson(*reply).dump() << "\n";
    return kExitOk;
  }
  std::set<std::string> protocols;
  for (const storage::RunRow& r : reply->runs) protocols.insert(r.info.protocol);
  const std::vector<std::string> keys = RunsKeys(*q, protocols);
  Table t(RunsHeadings(keys, protocols));
  for (size_t i = 0; i < reply->runs.size(); ++i) t.Add(RunsRow(*reply, i, keys));
  t.Print(out, a.csv);
  if (!a.csv) PrintPageNote(*reply, err);
  return kExitOk;
}

int RunSummary(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<History> history = OpenHistory(a, err, "summary", &code);
  if (!history) return code;
  Result<protocol::SummaryReply> reply = history->Summary(a.run_id);
  if (!reply.ok()) return Fail(err, "summary", reply.status());
  if (a.json) {
    out << ReplyJson(*reply).dump() << "\n";
    return kExitOk;
  }
  const storage::RunRow& r = reply->run;
  if (!a.csv) {
    out << RunLabel(r) << ": " << storage::RunStatusName(r.status) << ", preset "
        << Printable(r.info.preset, 64) << ", " << r.frames << " frames\n";
  }
  const json e = protocol::SummaryEvaluation(*reply);
  PrintEvaluation(e, a.per_sequence, a.csv, NoMetrics(e).empty() ? out : (a.csv ? err : out));
  return kExitOk;
}

namespace {

// The input fingerprints of a run's evaluation (server/input_fingerprint.h), as `cdkf show`
// prints them; nothing for a run without them (not ended, or ended by an earlier server).
void PrintInput(const json& evaluation, std::ostream& out) {
  if (!evaluation.is_object() || !evaluation.contains("input") ||
      !evaluation["input"].is_object()) {
    return;
  }
  const json& in = evaluation["input"];
  const auto count = [](const json& j, const char* key) {
    return j.contains(key) && j[key].is_number_integer() ? std::to_string(j[key].get<int64_t>())
                                                         : std::string("?");
  };
  out << "input:           sha256 " << Printable(TextOf(in, "sha256"), 64) << ", "
      << count(in, "frames") << " frames, " << count(in, "boxes") << " boxes\n";
  for (const json& agent : Items(in, "agents")) {
    out << "  agent " << count(agent, "index") << ": " << count(agent, "frames") << " frames, "
        << count(agent, "boxes") << " boxes, sha256 " << Printable(TextOf(agent, "sha256"), 64)
        << "\n";
  }
  const json& labels = Part(in, "labels");
  out << "  labels: " << count(labels, "frames") << " frames, " << count(labels, "boxes")
      << " boxes, sha256 " << Printable(TextOf(labels, "sha256"), 64) << "\n";
  const json& sequences = Part(in, "sequences");
  std::string list;
  for (const json& q : Items(sequences, "list")) {
    list += (list.empty() ? "" : ", ") + Printable(TextOf(q, "name"), 128) + " " +
            count(q, "first") + "-" + count(q, "last");
  }
  out << "  sequences: " << list << " (sha256 " << Printable(TextOf(sequences, "sha256"), 64)
      << ")\n";
}

// The weights of a configuration (none for one that is not an object): the tracker's and the
// error model's files with their SHA-256.
std::string WeightsOf(const json& config) {
  const json& tracker = Part(config, "tracker");
  std::string weights;
  if (tracker.contains("weights_sha256")) {
    weights = "tracker " + Printable(TextOf(tracker, "weights"), 256) +
              " sha256:" + Printable(TextOf(tracker, "weights_sha256"), 64);
  }
  if (config.contains("error_model_sha256")) {
    weights += (weights.empty() ? "" : ", ") + std::string("error model ") +
               Printable(TextOf(config, "error_model"), 256) +
               " sha256:" + Printable(TextOf(config, "error_model_sha256"), 64);
  }
  return weights;
}

// The agents a run records: NAME=FOLDER, and the absolute folder where it differs.
std::string AgentsOf(const storage::RunRow& r) {
  std::string agents;
  for (const json& ag : StoredAgents(r)) {
    agents += (agents.empty() ? "" : ", ") + Printable(TextOf(ag, "name"), 64) + "=" +
              Printable(TextOf(ag, "folder"), 1024);
    if (TextOf(ag, "absolute") != TextOf(ag, "folder")) {
      agents += " (" + Printable(TextOf(ag, "absolute"), 1024) + ")";
    }
  }
  return agents;
}

// The run's fields, one "label   value" line each ("-" for an empty one).
void PrintRunFields(const storage::RunRow& r, const json& config, std::ostream& out) {
  auto field = [&](const char* label, const std::string& value) {
    char head[32];
    std::snprintf(head, sizeof(head), "%-19s", label);
    out << head << (value.empty() ? "-" : value) << "\n";
  };
  field("run", std::to_string(r.id));
  field("name", Printable(r.info.name));
  field("status", std::string(storage::RunStatusName(r.status)));
  field("preset", Printable(r.info.preset, 128));
  field("dataset", Printable(r.info.dataset, 1024));
  field("protocol", r.info.protocol + ", IoU " + json(r.info.iou).dump());
  field("frames", std::to_string(r.frames));
  field("created", Printable(r.created, 32));
  field("finished", Printable(r.finished, 32));
  // The builds as "VERSION (commit HASH)"; runs stored before issue 30 have the version only.
  field("server build", Printable(r.info.software_version, 128));
  field("client build", Printable(r.info.client_version, 128));
  // The git commit of the directory the client ran in: the code and configuration being
  // evaluated, not the build that evaluated it.
  field("source under test", Printable(r.info.source_commit, 64));
  field("weights", WeightsOf(config));
  std::string tags;
  for (const auto& [k, v] : r.info.tags)
    tags += (tags.empty() ? "" : " ") + Printable(k, 64) + "=" + Printable(v, 256);
  field("tags", tags);
  field("note", Printable(r.info.note, 4096));
  field("agents", AgentsOf(r));
}

}  // namespace

int RunShow(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<History> history = OpenHistory(a, err, "show", &code);
  if (!history) return code;
  Result<protocol::SummaryReply> reply = history->Summary(a.run_id);
  if (!reply.ok()) return Fail(err, "show", reply.status());
  if (a.json) {
    out << ReplyJson(*reply).dump() << "\n";
    return kExitOk;
  }
  const json config = protocol::SummaryConfig(*reply);
  const json evaluation = protocol::SummaryEvaluation(*reply);
  PrintRunFields(reply->run, config, out);
  PrintInput(evaluation, out);
  out << "configuration:\n";
  if (config.is_object()) {
    std::string text = config.dump(2);
    for (size_t at = 0; at < text.size();) {  // indented, escaped line by line
      const size_t nl = std::min(text.find('\n', at), text.size());
      out << "  " << Printable(text.substr(at, nl - at), 4096) << "\n";
      at = nl + 1;
    }
  } else {
    out << "  -\n";
  }
  out << "metrics:\n";
  if (const std::string why = NoMetrics(evaluation); !why.empty()) {
    out << "  " << why << "\n";
  } else {
    PrintMetricsTable(evaluation, false, false, out);
  }
  return kExitOk;
}

int RunTracks(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<History> history = OpenHistory(a, err, "tracks", &code);
  if (!history) return code;
  Result<protocol::TracksReply> reply =
      history->Tracks(protocol::TracksRequest{a.run_id, a.sequence, a.frame});
  if (!reply.ok()) return Fail(err, "tracks", reply.status());
  if (a.json) {
    out << ReplyJson(*reply).dump() << "\n";
    return kExitOk;
  }
  Table t({{"frame"}, {"id"}, {"x"}, {"y"}, {"z"}, {"l"}, {"w"}, {"h"}, {"yaw"}, {"score"}});
  auto f = [](double v, int decimals) {
    char buf[48];
    std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
    return std::string(buf);
  };
  for (const storage::TrackRow& r : reply->tracks) {
    t.Add({std::to_string(r.frame), std::to_string(r.track_id), f(r.box.x, 3), f(r.box.y, 3),
           f(r.box.z, 3), f(r.box.l, 3), f(r.box.w, 3), f(r.box.h, 3), f(r.box.yaw, 4),
           f(r.score, 4)});
  }
  t.Print(out, a.csv);
  return kExitOk;
}

int RunExport(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::unique_ptr<History> history = OpenHistory(a, err, "export", &code);
  if (!history) return code;
  Result<protocol::SummaryReply> summary = history->Summary(a.run_id);
  if (!summary.ok()) return Fail(err, "export", summary.status());
  const json evaluation = summary->evaluation_json.empty()
                              ? json(nullptr)
                              : dataset::ParseJsonOrDiscarded(summary->evaluation_json);
  if (!evaluation.is_object() || !evaluation.contains("per_sequence")) {
    err << "cdkf export: run " << a.run_id << " has not finished (no sequences recorded yet)\n";
    return kExitServerError;
  }
  std::error_code ec;
  std::filesystem::create_directories(a.out_dir, ec);
  if (ec) {
    err << "cdkf export: " << a.out_dir << ": cannot create: " << ec.message() << "\n";
    return kExitUsage;
  }
  int files = 0, lines = 0;
  json written = json::array();
  for (const auto& [name, v] : evaluation["per_sequence"].items()) {
    Result<protocol::TracksReply> tracks =
        history->Tracks(protocol::TracksRequest{a.run_id, name, -1});
    if (!tracks.ok()) return Fail(err, "export", tracks.status());
    std::string text;
    for (const storage::TrackRow& t : tracks->tracks) {
      tracker::TrackOutput o;
      o.id = t.track_id;
      o.box = t.box;
      o.info.type = t.type;
      o.info.score = t.score;
      text += dataset::FormatResultLine(t.frame, o);
      ++lines;
    }
    if (Status st = dataset::WriteTextFile(a.out_dir + "/" + name + ".txt", text); !st.ok()) {
      err << "cdkf export: " << st.message() << "\n";
      return kExitUsage;
    }
    ++files;
    written.push_back(a.out_dir + "/" + name + ".txt");
  }
  if (a.json) {  // schema/json/export.schema.json
    out << json{{"run", a.run_id}, {"out", a.out_dir}, {"files", written}, {"lines", lines}}.dump()
        << "\n";
    return kExitOk;
  }
  out << "cdkf export: run " << a.run_id << ": " << files << " result files, " << lines
      << " lines -> " << a.out_dir << "\n";
  return kExitOk;
}

int RunTag(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  Result<std::map<std::string, std::string>> set = ParseTagAssignments(a.tags);
  if (!set.ok()) {
    err << "cdkf tag: " << set.status().message() << "\n";
    return kExitUsage;
  }
  protocol::UpdateRunRequest r;
  r.run_id = a.run_id;
  r.set_tags = std::move(*set);
  for (const std::string& k : a.remove_tags) {
    if (Status s = storage::ValidateTag(k, "", "--remove"); !s.ok()) {
      err << "cdkf tag: " << s.message() << "\n";
      return kExitUsage;
    }
    if (r.set_tags.count(k) != 0) {
      err << "cdkf tag: tag " << k << " is both set and removed\n";
      return kExitUsage;
    }
    r.remove_tags.push_back(k);
  }
  if (a.note_given) {
    if (Status s = storage::ValidateNote(a.note, "--note"); !s.ok()) {
      err << "cdkf tag: " << s.message() << "\n";
      return kExitUsage;
    }
    r.note = a.note;
  }
  if (r.set_tags.empty() && r.remove_tags.empty() && !r.note) {
    err << "cdkf tag: nothing to change: give tags KEY=VALUE, --remove KEY or --note TEXT\n";
    return kExitUsage;
  }
  int code = 0;
  std::shared_ptr<Session> session = Connect(a, err, "tag", &code);
  if (!session) return code;
  r.credential = LoadCredential(a, a.run_id);
  protocol::UpdateRunReply reply;
  if ((code = Ask(*session, r, "tag", &reply, err)) != kExitOk) return code;
  if (a.json) {
    out << ReplyJson(reply).dump() << "\n";
    return kExitOk;
  }
  std::string tags;
  for (const auto& [k, v] : reply.run.info.tags)
    tags += (tags.empty() ? "" : " ") + Printable(k, 64) + "=" + Printable(v, 256);
  out << "cdkf tag: run " << a.run_id << " tags: " << (tags.empty() ? "(none)" : tags)
      << "; note: " << (reply.run.info.note.empty() ? "(none)" : Printable(reply.run.info.note))
      << "\n";
  return kExitOk;
}

int RunDelete(const ServiceArgs& a, std::ostream& out, std::ostream& err) {
  int code = 0;
  std::shared_ptr<Session> session = Connect(a, err, "delete", &code);
  if (!session) return code;
  protocol::DeleteRunReply reply;
  code = Ask(*session, protocol::DeleteRunRequest{a.run_id, LoadCredential(a, a.run_id)}, "delete",
             &reply, err);
  if (code != kExitOk) return code;
  ForgetCredential(a, a.run_id);
  if (a.json) {
    out << json{{"deleted", a.run_id}}.dump() << "\n";
  } else {
    out << "cdkf delete: run " << a.run_id << " deleted\n";
  }
  return kExitOk;
}

}  // namespace cdkf::client
