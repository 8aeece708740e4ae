#include "cdkf/protocol/run_query.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <variant>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/text_fields.h"

namespace cdkf::protocol {

namespace {

using nlohmann::json;

constexpr const char* kNumberFields[] = {"id", "frames", "iou"};
constexpr const char* kTextFields[] = {"name",    "preset",   "dataset", "status",
                                       "created", "protocol", "note",    "input"};
constexpr const char* kProtocols[] = {"ab3dmot", "3d"};

bool In(const std::string& key, const auto& names) {
  return std::find_if(std::begin(names), std::end(names),
                      [&](const char* n) { return key == n; }) != std::end(names);
}

// Why KEY is not a key of a condition or sort; "" when it is one.
std::string UnknownKey(const std::string& key) {
  if (key.empty()) return "no key";
  if (dataset::FindMetric(key) != nullptr || In(key, kNumberFields) || In(key, kTextFields)) {
    return "";
  }
  const size_t dot = key.find('.');
  if (dot != std::string::npos && dot + 1 < key.size()) {
    const std::string head = key.substr(0, dot), rest = key.substr(dot + 1);
    if (head == "tag" || head == "config") return "";
    if (In(head, kProtocols) && dataset::FindMetric(rest) != nullptr) return "";
  }
  return "unknown key '" + key + "' (a metric: " + dataset::MetricList() +
         "; PROTOCOL.METRIC with PROTOCOL ab3dmot or 3d; id frames iou name preset dataset input "
         "status created protocol note; tag.KEY; config.PATH)";
}

// A key as the user may spell it: metric and field names in any case, tag and configuration
// keys as given.
std::string NormalKey(const std::string& key);

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string NormalKey(const std::string& key) {
  const std::string lower = Lower(key);
  if (lower == "tags" || dataset::FindMetric(lower) != nullptr || In(lower, kNumberFields) ||
      In(lower, kTextFields)) {
    return lower;
  }
  return key;
}

using Value = std::variant<std::monostate, double, std::string>;

// One run with what its keys read.
struct Candidate {
  storage::RunRow row;
  std::map<std::string, double> headline;  // the run's own protocol
  // Every protocol's, as "PROTOCOL.METRIC" (the parsed evaluation is not kept: 1,000 runs of
  // V2V4Real's 32 sequences held 140 MB of it).
  std::map<std::string, double> by_protocol;
  std::string input;  // the evaluation's input fingerprint ("": none)
  json config;        // parsed on first use of config.PATH
  bool config_parsed = false;
};

Value MetricOf(const json& evaluation, const std::string& protocol, const std::string& metric) {
  if (!evaluation.is_object()) return {};
  const auto overall = evaluation.find("overall");
  if (overall == evaluation.end() || !overall->is_object()) return {};
  const auto p = overall->find(protocol);
  if (p == overall->end() || !p->is_object()) return {};
  const auto v = p->find(metric);
  if (v == p->end() || !v->is_number()) return {};
  return v->get<double>();
}

bool Usable(const json& evaluation) {
  if (!evaluation.is_object()) return false;
  for (const char* ended : {"aborted", "abandoned", "error"})
    if (evaluation.contains(ended)) return false;
  const auto e = evaluation.find("evaluated");
  return e == evaluation.end() || !e->is_boolean() || e->get<bool>();
}

Value ValueOf(Candidate& c, const std::string& key) {
  const storage::RunRow& r = c.row;
  if (key == "id") return static_cast<double>(r.id);
  if (key == "frames") return static_cast<double>(r.frames);
  if (key == "iou") return r.info.iou;
  if (key == "name") return r.info.name;
  if (key == "preset") return r.info.preset;
  if (key == "dataset") return r.info.dataset;
  if (key == "status") return std::string(storage::RunStatusName(r.status));
  if (key == "created") return r.created;
  if (key == "protocol") return r.info.protocol;
  if (key == "note") return r.info.note;
  if (key == "input") return c.input.empty() ? Value{} : Value{c.input};
  if (key == "tags") {  // a column only (ParseRunColumn)
    std::string tags;
    for (const auto& [k, v] : r.info.tags) tags += (tags.empty() ? "" : " ") + k + "=" + v;
    return tags;
  }
  if (dataset::FindMetric(key) != nullptr) {
    const auto it = c.headline.find(key);
    return it == c.headline.end() ? Value{} : Value{it->second};
  }
  const size_t dot = key.find('.');
  const std::string head = key.substr(0, dot), rest = key.substr(dot + 1);
  if (head == "tag") {
    const auto it = r.info.tags.find(rest);
    return it == r.info.tags.end() ? Value{} : Value{it->second};
  }
  if (head == "config") {
    if (!c.config_parsed) {
      c.config = dataset::ParseJsonOrDiscarded(r.info.config_json);
      c.config_parsed = true;
    }
    const json* at = &c.config;
    size_t from = 0;
    while (at != nullptr && from <= rest.size()) {
      const size_t end = std::min(rest.find('.', from), rest.size());
      const std::string part = rest.substr(from, end - from);
      if (!at->is_object() || !at->contains(part)) return {};
      at = &(*at)[part];
      from = end + 1;
    }
    if (at->is_number()) return at->get<double>();
    if (at->is_boolean()) return std::string(at->get<bool>() ? "true" : "false");
    if (at->is_string()) return at->get<std::string>();
    return {};
  }
  const auto it = c.by_protocol.find(key);  // PROTOCOL.METRIC
  return it == c.by_protocol.end() ? Value{} : Value{it->second};
}

bool Compare(const auto& a, const std::string& op, const auto& b) {
  if (op == ">=") return a >= b;
  if (op == "<=") return a <= b;
  if (op == ">") return a > b;
  if (op == "<") return a < b;
  if (op == "==") return a == b;
  return a != b;  // "!="
}

// Metrics are stored with two decimals: a condition compares them to 1e-9.
bool Passes(const Value& v, const RunCondition& c) {
  if (std::holds_alternative<std::monostate>(v)) return false;
  if (const double* d = std::get_if<double>(&v)) {
    if (!c.number) return false;  // a number against text: never
    const double x = *d, y = *c.number;
    constexpr double kEps = 1e-9;
    if (c.op == "==") return std::abs(x - y) <= kEps;
    if (c.op == "!=") return std::abs(x - y) > kEps;
    if (c.op == ">=") return x >= y - kEps;
    if (c.op == "<=") return x <= y + kEps;
    return Compare(x, c.op, y);
  }
  return Compare(std::get<std::string>(v), c.op, c.value);
}

// The overall metrics of a parsed evaluation in `protocol`, keyed "<prefix>METRIC".
void MetricsOf(const json& e, const std::string& protocol, const std::string& prefix,
               std::map<std::string, double>* out) {
  if (!Usable(e)) return;
  for (const dataset::MetricInfo& m : dataset::kSummaryMetrics) {
    if (const Value v = MetricOf(e, protocol, m.key); std::holds_alternative<double>(v)) {
      (*out)[prefix + m.key] = std::get<double>(v);
    }
  }
}

}  // namespace

Result<std::string> ParseRunColumn(const std::string& text) {
  std::string key = NormalKey(text);
  if (key == "tags") return key;
  if (const size_t dot = key.find('.'); dot != std::string::npos) {
    const std::string head = Lower(key.substr(0, dot)), rest = Lower(key.substr(dot + 1));
    if (In(head, kProtocols) && dataset::FindMetric(rest) != nullptr) key = head + "." + rest;
  }
  if (std::string why = UnknownKey(key); !why.empty()) {
    if (why.back() == ')') why.insert(why.size() - 1, "; tags: all of a run's tags");
    return Status::InvalidArgument("column '" + text + "': " + why);
  }
  return key;
}

Result<RunCondition> ParseRunCondition(const std::string& text) {
  auto bad = [&](const std::string& why) {
    return Status::InvalidArgument("where '" + text + "': " + why);
  };
  std::optional<dataset::Comparison> parts = dataset::SplitComparison(text);
  if (!parts) {
    return bad(
        "no comparison operator (expected KEY OP VALUE with OP one of >= <= > < == !=, "
        "e.g. samota>=80 or tag.split==val)");
  }
  RunCondition c;
  c.text = text;
  c.key = std::move(parts->left);
  // Metric names are case-insensitive as in cdkf gate; tag and configuration keys are not.
  if (const std::string lower = Lower(c.key);
      dataset::FindMetric(lower) != nullptr || In(lower, kNumberFields) || In(lower, kTextFields)) {
    c.key = lower;
  }
  if (std::string why = UnknownKey(c.key); !why.empty()) return bad(why);
  c.op = std::move(parts->op);
  if (c.op == "=") c.op = "==";
  if (c.op != ">=" && c.op != "<=" && c.op != ">" && c.op != "<" && c.op != "==" && c.op != "!=") {
    return bad("unknown operator '" + c.op + "' (one of >= <= > < == !=)");
  }
  c.value = std::move(parts->right);
  if (c.value.empty()) return bad("no value after '" + c.op + "'");
  char* end = nullptr;
  const double v = std::strtod(c.value.c_str(), &end);
  if (end == c.value.c_str() + c.value.size() && std::isfinite(v)) c.number = v;
  const bool numeric =
      dataset::FindMetric(c.key) != nullptr || In(c.key, kNumberFields) ||
      (c.key.find('.') != std::string::npos && In(c.key.substr(0, c.key.find('.')), kProtocols));
  if (numeric && !c.number) return bad("'" + c.value + "' is not a number, and " + c.key + " is");
  return c;
}

Result<RunSort> ParseRunSort(const std::string& text) {
  RunSort s;
  std::string key = text;
  if (const size_t colon = text.rfind(':'); colon != std::string::npos) {
    const std::string dir = Lower(text.substr(colon + 1));
    if (dir != "asc" && dir != "desc") {
      return Status::InvalidArgument("sort '" + text + "': the order is asc or desc, not '" +
                                     text.substr(colon + 1) + "'");
    }
    s.descending = dir == "desc";
    key = text.substr(0, colon);
  }
  if (const std::string lower = Lower(key);
      dataset::FindMetric(lower) != nullptr || In(lower, kNumberFields) || In(lower, kTextFields)) {
    key = lower;
  }
  if (std::string why = UnknownKey(key); !why.empty()) {
    return Status::InvalidArgument("sort '" + text + "': " + why);
  }
  s.key = key;
  return s;
}

Result<std::pair<std::string, std::optional<std::string>>> ParseTagFilter(const std::string& text) {
  const size_t eq = text.find('=');
  std::pair<std::string, std::optional<std::string>> tag;
  tag.first = text.substr(0, eq);
  if (eq != std::string::npos) tag.second = text.substr(eq + 1);
  CDKF_RETURN_IF_ERROR(storage::ValidateTag(tag.first, tag.second.value_or(""), "tag filter"));
  return tag;
}

namespace {

// The ids a scan reads from the store at a time.
constexpr int64_t kScanPage = 1000;

// The headline and per-protocol metrics of a run's stored evaluation, if it has one.
void ReadMetrics(RunReader& reader, Candidate* c) {
  if (Result<std::string> e = reader.GetEvaluation(c->row.id); e.ok()) {
    const json evaluation = dataset::ParseJsonOrDiscarded(*e);
    MetricsOf(evaluation, c->row.info.protocol, "", &c->headline);
    for (const char* p : kProtocols) {
      MetricsOf(evaluation, p, std::string(p) + ".", &c->by_protocol);
    }
    if (const auto in = evaluation.find("input"); in != evaluation.end() && in->is_object()) {
      if (const auto sha = in->find("sha256"); sha != in->end() && sha->is_string()) {
        c->input = sha->get<std::string>();
      }
    }
  }
}

// Whether `text` is an input fingerprint (64 hex digits): then --dataset matches it.
bool IsFingerprint(const std::string& text) {
  return text.size() == 64 &&
         std::all_of(text.begin(), text.end(), [](char ch) { return std::isxdigit(ch) != 0; });
}

}  // namespace

Result<QueryRunsReply> AnswerQueryRuns(const QueryRunsRequest& r, RunReader& reader,
                                       const std::string& owner) {
  storage::RunFilter filter;
  filter.name = r.name;
  filter.preset = r.preset;
  if (!r.status.empty()) {
    CDKF_ASSIGN_OR_RETURN(filter.status, storage::ParseRunStatus(r.status));
  }
  filter.since = r.since;
  // --dataset is a data set's name, or the fingerprint of a run's input (its evaluation's
  // input.sha256: the same data under any name or path).
  if (!IsFingerprint(r.dataset)) filter.dataset = r.dataset;
  filter.owner = owner;
  for (const std::string& t : r.tags) {
    CDKF_ASSIGN_OR_RETURN(auto tag, ParseTagFilter(t));
    filter.tags.push_back(std::move(tag));
  }
  std::vector<RunCondition> conditions;
  for (const std::string& w : r.where) {
    CDKF_ASSIGN_OR_RETURN(RunCondition c, ParseRunCondition(w));
    conditions.push_back(std::move(c));
  }
  if (IsFingerprint(r.dataset)) {
    CDKF_ASSIGN_OR_RETURN(RunCondition c, ParseRunCondition("input == " + Lower(r.dataset)));
    conditions.push_back(std::move(c));
  }
  CDKF_ASSIGN_OR_RETURN(RunSort sort, ParseRunSort(r.sort.empty() ? "id" : r.sort));
  std::vector<std::string> columns;
  for (const std::string& c : r.columns) {
    CDKF_ASSIGN_OR_RETURN(std::string key, ParseRunColumn(c));
    columns.push_back(std::move(key));
  }
  if (columns.size() > kMaxColumns) {
    return Status::InvalidArgument("query runs: " + std::to_string(columns.size()) +
                                   " columns, at most " + std::to_string(kMaxColumns));
  }
  // The values of the columns of a run, read before its configuration is dropped; keyed as the
  // request spelled them.
  const auto column_values = [&](Candidate& c) {
    std::map<std::string, std::variant<double, std::string>> values;
    for (size_t k = 0; k < columns.size(); ++k) {
      const Value v = ValueOf(c, columns[k]);
      if (const double* d = std::get_if<double>(&v)) values[r.columns[k]] = *d;
      if (const std::string* s = std::get_if<std::string>(&v)) values[r.columns[k]] = *s;
    }
    return values;
  };
  if (r.limit < 0 || r.offset < 0) {
    return Status::InvalidArgument("query runs: limit and offset must not be negative");
  }
  QueryRunsReply reply;
  reply.listing = true;
  reply.offset = r.offset;

  if (conditions.empty() && sort.key == "id") {  // the page, in the store
    filter.descending = sort.descending;
    filter.limit = r.limit;
    filter.offset = r.offset;
    CDKF_ASSIGN_OR_RETURN(reply.total, reader.CountRuns(filter));
    CDKF_ASSIGN_OR_RETURN(std::vector<storage::RunRow> rows, reader.ListRuns(filter));
    for (storage::RunRow& row : rows) {
      Candidate c;
      c.row = std::move(row);
      ReadMetrics(reader, &c);
      if (!columns.empty()) reply.columns.push_back(column_values(c));
      c.row.info.config_json.clear();  // a listing never carries configurations
      reply.runs.push_back(std::move(c.row));
      reply.metrics.push_back(std::move(c.headline));
    }
    return reply;
  }

  // A scan in pages of ids; each kept run keeps its sort value, not its configuration.
  std::vector<Candidate> kept;
  std::vector<std::map<std::string, std::variant<double, std::string>>> kept_columns;
  std::vector<std::pair<Value, size_t>> keys;
  filter.limit = kScanPage;
  for (;;) {
    CDKF_ASSIGN_OR_RETURN(std::vector<storage::RunRow> rows, reader.ListRuns(filter));
    for (storage::RunRow& row : rows) {
      filter.after_id = std::max(filter.after_id, row.id);
      Candidate c;
      c.row = std::move(row);
      ReadMetrics(reader, &c);
      bool pass = true;
      for (const RunCondition& cond : conditions) pass = pass && Passes(ValueOf(c, cond.key), cond);
      if (!pass) continue;
      keys.emplace_back(ValueOf(c, sort.key), kept.size());
      if (!columns.empty()) kept_columns.push_back(column_values(c));
      c.row.info.config_json.clear();  // a listing never carries configurations
      c.config = json();
      c.by_protocol.clear();
      kept.push_back(std::move(c));
    }
    if (static_cast<int64_t>(rows.size()) < kScanPage) break;
  }
  // Stable, so that equal keys keep the order of ids; a run without a value comes last.
  std::stable_sort(keys.begin(), keys.end(), [&](const auto& a, const auto& b) {
    const bool a_none = std::holds_alternative<std::monostate>(a.first);
    const bool b_none = std::holds_alternative<std::monostate>(b.first);
    if (a_none || b_none) return !a_none && b_none;
    if (a.first.index() != b.first.index()) return a.first.index() < b.first.index();
    return sort.descending ? b.first < a.first : a.first < b.first;
  });
  reply.total = static_cast<int64_t>(kept.size());
  for (size_t k = static_cast<size_t>(std::min<int64_t>(r.offset, reply.total));
       k < keys.size() && (r.limit == 0 || static_cast<int64_t>(reply.runs.size()) < r.limit);
       ++k) {
    Candidate& c = kept[keys[k].second];
    reply.runs.push_back(std::move(c.row));
    reply.metrics.push_back(std::move(c.headline));
    if (!columns.empty()) reply.columns.push_back(std::move(kept_columns[keys[k].second]));
  }
  return reply;
}

}  // namespace cdkf::protocol
