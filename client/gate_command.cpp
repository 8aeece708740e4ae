// cdkf gate: an evaluation gate for CI. Evaluates result files exactly like `cdkf eval --json`
// (or takes the stored evaluation of a cdkf-server run), checks the metrics against requirements
// ("samota>=85", "ids<=120") and against a baseline summary, prints a pass/fail table, writes
// JUnit XML and JSON reports, and exits 1 when a check fails.
//
// Baseline rules (--baseline FILE):
//  * percentage metrics where higher is better (samota amota amotp mota motp mt recall
//    precision) fail when they drop by more than --max-drop points (default 0.5);
//  * ml (a percentage, lower is better) fails when it rises by more than --max-drop points;
//  * the counts ids frag fp fn (lower is better) are reported only, unless --max-increase N
//    (absolute) or N% (of the baseline value) is given; tp is always reported only.
// A check whose value is n/a (no true positive, say) fails; a baseline without that metric is
// reported only.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/evaluated_data.h"
#include "cdkf/dataset/text_fields.h"
#include "cdkf/eval/tracking_eval.h"
#include "commands.h"
#include "rpc.h"
#include "service_util.h"
#include "svg_plot.h"

namespace cdkf::client {

namespace {

using nlohmann::json;

constexpr const char* kPrefix = "cdkf gate: ";

using dataset::Better;
using dataset::FindMetric;
using dataset::MetricInfo;
using dataset::MetricList;
constexpr const auto& kMetrics = dataset::kSummaryMetrics;

// Tolerance of comparisons: the metrics are written with two decimals.
constexpr double kEps = 1e-9;

std::string Fmt(double v, bool percent) {
  if (!std::isfinite(v)) return "n/a";
  char buf[48];
  if (percent) {
    std::snprintf(buf, sizeof(buf), "%.2f", v);
  } else {
    std::snprintf(buf, sizeof(buf), "%.15g", v);
  }
  std::string s = buf;
  if (s == "-0.00") s = "0.00";
  return s;
}

// A number as given by the user: shortest round trip.
std::string FmtGiven(double v) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.15g", v);
  return buf;
}

double Round2(double v) { return std::round(v * 100.0) / 100.0; }

double Value(const json& metrics, const std::string& key) {
  if (!metrics.contains(key) || !metrics[key].is_number()) return NAN;
  return metrics[key].get<double>();
}

enum class Outcome { kPass, kFail, kInfo };
const char* OutcomeName(Outcome o) {
  return o == Outcome::kPass ? "pass" : o == Outcome::kFail ? "fail" : "info";
}

struct Check {
  std::string name;  // e.g. "samota>=85" or "baseline samota"
  std::string kind;  // "require" | "baseline"
  std::string metric;
  double value = NAN;
  std::string rule;    // the requirement / baseline column of the table
  double delta = NAN;  // baseline checks: value - baseline
  Outcome outcome = Outcome::kPass;
  std::string message;
  // JSON extras.
  json details = json::object();
};

bool Compare(double v, const std::string& op, double t) {
  if (op == ">=") return v >= t - kEps;
  if (op == "<=") return v <= t + kEps;
  if (op == ">") return v > t + kEps;
  if (op == "<") return v < t - kEps;
  return std::fabs(v - t) <= kEps;  // ==
}

Check RequirementCheck(const Requirement& r, const json& metrics) {
  const MetricInfo& m = *FindMetric(r.metric);
  Check c;
  c.name = r.metric + r.op + FmtGiven(r.value);
  c.kind = "require";
  c.metric = r.metric;
  c.value = Value(metrics, r.metric);
  c.rule = r.op + " " + FmtGiven(r.value);
  c.details = {{"op", r.op}, {"threshold", r.value}, {"expression", r.text}};
  if (!std::isfinite(c.value)) {
    c.outcome = Outcome::kFail;
    c.message = r.metric + " is n/a, so it cannot be " + r.op + " " + FmtGiven(r.value);
  } else if (Compare(c.value, r.op, r.value)) {
    c.outcome = Outcome::kPass;
    c.message = r.metric + " " + Fmt(c.value, m.percent) + " " + r.op + " " + FmtGiven(r.value);
  } else {
    c.outcome = Outcome::kFail;
    c.message =
        r.metric + " " + Fmt(c.value, m.percent) + " is not " + r.op + " " + FmtGiven(r.value);
  }
  return c;
}

// --max-increase: absolute count, or percent of the baseline value when it ends in '%'.
struct IncreaseLimit {
  bool set = false;
  bool relative = false;
  double amount = 0;
  double For(double baseline) const { return relative ? baseline * amount / 100.0 : amount; }
  std::string Text() const { return FmtGiven(amount) + (relative ? "%" : ""); }
};

// A metric's value as JSON: a count as an integer, null when not finite.
json NumberJson(double v, const MetricInfo& m) {
  if (!std::isfinite(v)) return nullptr;
  return m.percent ? json(v) : json(static_cast<int64_t>(std::llround(v)));
}

Check BaselineCheck(const MetricInfo& m, const json& metrics, const json& base, double max_drop,
                    const IncreaseLimit& inc) {
  Check c;
  c.name = std::string("baseline ") + m.key;
  c.kind = "baseline";
  c.metric = m.key;
  c.value = Value(metrics, m.key);
  const double b = Value(base, m.key);
  c.details["baseline"] = NumberJson(b, m);
  if (!std::isfinite(b)) {
    c.outcome = Outcome::kInfo;
    c.rule = "baseline n/a";
    c.message = std::string(m.key) + ": the baseline has no value; not checked";
    return c;
  }
  c.rule = "baseline " + Fmt(b, m.percent);
  if (std::isfinite(c.value)) c.delta = m.percent ? Round2(c.value - b) : c.value - b;
  c.details["delta"] = NumberJson(c.delta, m);
  const std::string now = std::string(m.key) + " " + Fmt(c.value, m.percent) + " (baseline " +
                          Fmt(b, m.percent) + ", delta " +
                          (std::isfinite(c.delta) && c.delta > 0 ? "+" : "") +
                          Fmt(c.delta, m.percent) + ")";
  double limit = NAN;  // the largest allowed change in the bad direction
  if (m.percent) {
    limit = max_drop;
    c.rule += m.better == Better::kHigher ? ", drop <= " : ", rise <= ";
    c.rule += Fmt(max_drop, true);
    c.details["max_drop"] = max_drop;
  } else if (m.better == Better::kLower && inc.set) {
    limit = inc.For(b);
    c.rule += ", rise <= " + inc.Text();
    c.details["max_increase"] = inc.Text();
  }
  if (!std::isfinite(limit)) {
    c.outcome = Outcome::kInfo;
    c.rule += " (report only)";
    c.message = now + "; report only";
    return c;
  }
  c.details["limit"] = limit;
  if (!std::isfinite(c.value)) {
    c.outcome = Outcome::kFail;
    c.message = std::string(m.key) + " is n/a (baseline " + Fmt(b, m.percent) + ")";
    return c;
  }
  const double worse = m.better == Better::kHigher ? -c.delta : c.delta;
  if (worse > limit + kEps) {
    c.outcome = Outcome::kFail;
    c.message = now + ": " + (m.better == Better::kHigher ? "dropped" : "rose") + " by " +
                Fmt(worse, m.percent) + ", more than " + Fmt(limit, m.percent);
  } else {
    c.outcome = Outcome::kPass;
    c.message = now;
  }
  return c;
}

Result<IncreaseLimit> ParseIncrease(const std::string& text) {
  IncreaseLimit inc;
  if (text.empty()) return inc;
  std::string t = text;
  if (t.back() == '%') {
    inc.relative = true;
    t.pop_back();
  }
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (t.empty() || end != t.c_str() + t.size() || !std::isfinite(v) || v < 0) {
    return Status::InvalidArgument("--max-increase '" + text +
                                   "': expected a count N >= 0 or a percentage N%");
  }
  inc.set = true;
  inc.amount = v;
  return inc;
}

// What an evaluation was made of (cdkf/dataset/evaluated_data.h): a baseline compares only
// when DataDifferences finds none, the check cdkf compare makes between runs.
using Evaluated = dataset::EvaluatedData;

int64_t IntOr(const json& j, const char* key, int64_t fallback) {
  return j.is_object() && j.contains(key) && j[key].is_number_integer() ? j[key].get<int64_t>()
                                                                        : fallback;
}
double DoubleOr(const json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : NAN;
}

// Of an object with the fields protocol, iou, sequences, frames and class: cdkf eval --json's top
// level, or the "evaluated" of a cdkf gate --json report.
Evaluated EvaluatedOfFields(const json& v) {
  Evaluated e;
  e.protocol = TextOf(v, "protocol");
  e.iou = DoubleOr(v, "iou");
  e.sequences = IntOr(v, "sequences", -1);
  e.frames = IntOr(v, "frames", -1);
  e.object_class = TextOf(v, "class");
  return e;
}

// Of a baseline document in any of the forms BaselineMetrics takes.
Evaluated EvaluatedOfBaseline(const json& j, const std::string& protocol) {
  if (j.contains("evaluated") && j["evaluated"].is_object()) {  // cdkf gate --json
    return EvaluatedOfFields(j["evaluated"]);
  }
  if (j.contains("evaluation") && j["evaluation"].is_object()) {  // cdkf summary / submit
    int64_t frames = IntOr(j, "frames", -1);
    if (j.contains("run")) frames = IntOr(j["run"], "frames", frames);
    return dataset::EvaluatedOfStored(j["evaluation"], protocol, frames);
  }
  return EvaluatedOfFields(j);  // cdkf eval --json
}

// The metrics block of a baseline file: "metrics" of a cdkf eval --json or cdkf gate --json
// report, the evaluation.overall.<protocol> of cdkf summary/submit --json, or the top level of
// cdkf eval --json before version 0.3 (files users keep).
Result<json> BaselineMetrics(const std::string& path, const std::string& protocol,
                             Evaluated* evaluated) {
  CDKF_ASSIGN_OR_RETURN(const std::string text,
                        dataset::ReadBoundedFile(path, dataset::kMaxJsonBytes, "--baseline"));
  CDKF_ASSIGN_OR_RETURN(const json j, dataset::ParseJson(text, "--baseline " + path));
  if (!j.is_object()) return Status::InvalidArgument("--baseline " + path + ": not a JSON object");
  if (std::string why; j.contains("evaluation") && NotEvaluated(j["evaluation"], &why)) {
    return Status::InvalidArgument("--baseline " + path + ": its run was not evaluated (" + why +
                                   "): nothing to compare against");
  }
  *evaluated = EvaluatedOfBaseline(j, protocol);
  const json* block = &j;
  if (j.contains("metrics") && j["metrics"].is_object()) {
    block = &j["metrics"];
  } else if (j.contains("evaluation") && j["evaluation"].is_object()) {
    const json& e = j["evaluation"];
    if (!e.contains("overall") || !e["overall"].contains(protocol)) {
      return Status::InvalidArgument("--baseline " + path + ": evaluation.overall." + protocol +
                                     " is missing");
    }
    block = &e["overall"][protocol];
  }
  bool any = false;
  int numbers = 0;
  for (const MetricInfo& m : kMetrics) {
    if (!block->contains(m.key)) continue;
    any = true;
    const json& v = (*block)[m.key];
    if (v.is_number()) {
      ++numbers;
    } else if (!v.is_null()) {  // null is n/a (not finite), as cdkf eval --json writes it
      return Status::InvalidArgument("--baseline " + path + ": " + m.key + " is a " +
                                     v.type_name() + ", not a number");
    }
  }
  if (any && numbers == 0) {
    return Status::InvalidArgument("--baseline " + path +
                                   ": every metric is null (n/a): nothing to compare against");
  }
  if (!any) {
    return Status::InvalidArgument(
        "--baseline " + path +
        ": no metrics found (expected the output of cdkf eval --json, cdkf gate --json or "
        "cdkf summary --json)");
  }
  return *block;
}

// Reads --require-file: one requirement per line; blank lines and '#' comments are skipped.
Status ReadRequirementFile(const std::string& path, std::vector<Requirement>* out) {
  Result<std::vector<std::string>> lines = dataset::ReadLines(path);
  if (!lines.ok()) return Status::NotFound("--require-file " + path + ": cannot read the file");
  for (size_t i = 0; i < lines->size(); ++i) {
    std::string l = (*lines)[i];
    if (const size_t hash = l.find('#'); hash != std::string::npos) l.erase(hash);
    const std::string t(dataset::Trim(l));
    if (t.empty()) continue;
    Result<Requirement> r = ParseRequirement(t);
    if (!r.ok()) return r.status().WithPrefix(path + ":" + std::to_string(i + 1));
    out->push_back(*r);
  }
  return Status::Ok();
}

// The evaluation of the result files, through `cdkf eval --json` itself.
int EvaluateFiles(const GateArgs& a, json* metrics, Evaluated* evaluated, std::string* source,
                  std::ostream& err) {
  namespace fs = std::filesystem;
  for (const auto& [opt, dir] :
       {std::pair<const char*, std::string>{"--labels", a.labels}, {"--results", a.results}}) {
    if (dir.empty()) {
      err << kPrefix << opt << " is required (or --run RUN)\n";
      return kExitUsage;
    }
    if (!fs::is_directory(dir)) {
      err << kPrefix << opt << " " << dir << ": not a directory\n";
      return kExitUsage;
    }
  }
  if (a.seqmap.empty()) {
    err << kPrefix << "--seqmap is required (or --run RUN)\n";
    return kExitUsage;
  }
  if (a.object_class != "car" && a.object_class != "pedestrian" && a.object_class != "cyclist") {
    err << kPrefix << "--class " << a.object_class << ": expected car, pedestrian or cyclist\n";
    return kExitUsage;
  }
  if (!(a.iou > 0 && a.iou <= 1)) {
    err << kPrefix << "--iou " << a.iou << ": expected a value in (0, 1]\n";
    return kExitUsage;
  }
  EvalArgs e;
  e.labels = a.labels;
  e.seqmap = a.seqmap;
  e.results = a.results;
  e.protocol = a.protocol;
  e.iou = a.iou;
  e.classes = {a.object_class};
  e.fixed = a.fixed;
  e.json = true;
  std::ostringstream eout, eerr;
  const int rc = RunEval(e, eout, eerr);
  // Pass eval's messages on under this command's name.
  std::istringstream lines(eerr.str());
  for (std::string l; std::getline(lines, l);) {
    if (l.rfind("cdkf eval: ", 0) == 0) l = kPrefix + l.substr(11);
    err << l << "\n";
  }
  if (rc != 0) return kExitUsage;
  const json doc = json::parse(eout.str());
  *metrics = doc["metrics"];
  *evaluated = EvaluatedOfFields(doc);  // cdkf eval --json records its class too
  *source = "results " + a.results + " (labels " + a.labels + ", seqmap " + a.seqmap + ")";
  return kExitOk;
}

// The stored evaluation of a run.
int FetchRun(const GateArgs& a, json* metrics, Evaluated* evaluated, json* run, std::string* source,
             std::ostream& err) {
  if (!a.labels.empty() || !a.results.empty() || !a.seqmap.empty() || a.fixed) {
    err << kPrefix
        << "--run takes the server's stored evaluation; --labels, --seqmap, --results "
           "and --fixed are for result files\n";
    return kExitUsage;
  }
  int code = kExitOk;
  std::shared_ptr<Session> session = Connect(a.service, err, "gate", &code);
  if (!session) return code;
  json j;
  code = FetchSummary(*session, a.run_id, "gate", &j, err);
  if (code != kExitOk) return code;
  *run = j["run"];
  const json& e = j["evaluation"];
  const std::string status = j["run"].value("status", "");
  if (status != "complete") {
    err << kPrefix << "run " << a.run_id << " is " << status
        << ", not complete: it has no evaluation to gate\n";
    return kExitServerError;
  }
  if (std::string why; NotEvaluated(e, &why)) {
    err << kPrefix << "run " << a.run_id << " was not evaluated (" << why
        << "): there is nothing to gate\n";
    return kExitUsage;
  }
  if (!e.is_object() || !e.contains("overall") || !e["overall"].contains(a.protocol)) {
    err << kPrefix << "run " << a.run_id << " has no stored evaluation for protocol " << a.protocol
        << "\n";
    return kExitServerError;
  }
  *metrics = e["overall"][a.protocol];
  *evaluated = dataset::EvaluatedOfStored(e, a.protocol, IntOr(j["run"], "frames", -1));
  *source = "run " + std::to_string(a.run_id) + " '" + j["run"].value("name", "") +
            "' (partition " + a.service.partition + ")";
  return kExitOk;
}

std::string JunitXml(const std::vector<Check>& checks, const std::string& protocol,
                     const std::string& source) {
  int failures = 0, skipped = 0;
  for (const Check& c : checks) {
    failures += c.outcome == Outcome::kFail;
    skipped += c.outcome == Outcome::kInfo;
  }
  const std::string counts = " tests=\"" + std::to_string(checks.size()) + "\" failures=\"" +
                             std::to_string(failures) + "\" errors=\"0\"";
  std::string x = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  x += "<testsuites name=\"cdkf-gate\"" + counts + ">\n";
  x += "  <testsuite name=\"cdkf-gate\"" + counts + " skipped=\"" + std::to_string(skipped) +
       "\">\n";
  x += "    <properties>\n      <property name=\"protocol\" value=\"" + XmlEscape(protocol) +
       "\"/>\n      <property name=\"source\" value=\"" + XmlEscape(source) +
       "\"/>\n    </properties>\n";
  for (const Check& c : checks) {
    x += "    <testcase classname=\"cdkf-gate." + c.kind + "\" name=\"" + XmlEscape(c.name) + "\"";
    if (c.outcome == Outcome::kPass) {
      x += "/>\n";
      continue;
    }
    x += ">\n";
    if (c.outcome == Outcome::kFail) {
      x += "      <failure message=\"" + XmlEscape(c.message) + "\" type=\"" + c.kind + "\">" +
           XmlEscape(c.message) + "</failure>\n";
    } else {
      x += "      <skipped message=\"" + XmlEscape(c.message) + "\"/>\n";
    }
    x += "    </testcase>\n";
  }
  x += "  </testsuite>\n</testsuites>\n";
  return x;
}

Status WriteFile(const std::string& option, const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return Status::IoError(option + " " + path + ": cannot write the file");
  f << text;
  f.close();
  if (!f) return Status::IoError(option + " " + path + ": cannot write the file");
  return Status::Ok();
}

// What a gate checks, read from its options before any evaluation.
struct GatePlan {
  std::vector<Requirement> reqs;  // --require, then --require-file's
  IncreaseLimit inc;              // --max-increase
  json base;                      // the baseline's metrics, null without --baseline
  Evaluated base_evaluated;       // what the baseline evaluated
};

// Reads the options: every usage error before any evaluation. nullopt after printing why.
std::optional<GatePlan> ReadGatePlan(const GateArgs& a, std::ostream& err) {
  if (!eval::ParseProtocol(a.protocol).ok()) {
    err << kPrefix << "--protocol " << a.protocol << ": expected ab3dmot or 3d\n";
    return std::nullopt;
  }
  GatePlan plan;
  for (const std::string& r : a.require) {
    Result<Requirement> p = ParseRequirement(r);
    if (!p.ok()) {
      err << kPrefix << "--require: " << p.status().message() << "\n";
      return std::nullopt;
    }
    plan.reqs.push_back(*p);
  }
  if (!a.require_file.empty()) {
    if (Status st = ReadRequirementFile(a.require_file, &plan.reqs); !st.ok()) {
      err << kPrefix << st.message() << "\n";
      return std::nullopt;
    }
  }
  if (!std::isfinite(a.max_drop) || a.max_drop < 0) {
    err << kPrefix << "--max-drop " << a.max_drop << ": expected points >= 0\n";
    return std::nullopt;
  }
  Result<IncreaseLimit> inc = ParseIncrease(a.max_increase);
  if (!inc.ok()) {
    err << kPrefix << inc.status().message() << "\n";
    return std::nullopt;
  }
  plan.inc = *inc;
  if (plan.reqs.empty() && a.baseline.empty()) {
    err << kPrefix << "nothing to check: give --require, --require-file or --baseline\n";
    return std::nullopt;
  }
  if (!a.baseline.empty()) {
    Result<json> b = BaselineMetrics(a.baseline, a.protocol, &plan.base_evaluated);
    if (!b.ok()) {
      err << kPrefix << b.status().message() << "\n";
      return std::nullopt;
    }
    plan.base = *b;
  }
  return plan;
}

// Whether the baseline is one of this evaluation: a baseline of another protocol, IoU
// threshold, class or data set is not (a warning with --allow-mismatch, else false after
// printing why).
bool BaselineComparable(const GateArgs& a, const GatePlan& plan, const Evaluated& evaluated,
                        std::ostream& err) {
  if (a.baseline.empty()) return true;
  const Evaluated& base_evaluated = plan.base_evaluated;
  if (base_evaluated.AllUnknown()) {
    err << kPrefix << "warning: --baseline " << a.baseline
        << " does not say what it evaluated (protocol, IoU, sequences): not checked against "
        << evaluated.Describe() << "\n";
  }
  const std::vector<std::string> differ =
      dataset::DataDifferences(base_evaluated, evaluated, "the baseline", "this evaluation");
  if (differ.empty()) return true;
  const std::string list = dataset::JoinDifferences(differ);
  err << kPrefix << (a.allow_mismatch ? "warning: " : "") << "--baseline " << a.baseline
      << " evaluated " << base_evaluated.Describe() << ", this evaluation " << evaluated.Describe()
      << " (baseline vs now: " << list << ")"
      << (a.allow_mismatch ? "; compared anyway (--allow-mismatch)"
                           : ": not comparable; evaluate both the same way, or give "
                             "--allow-mismatch to compare anyway")
      << "\n";
  return a.allow_mismatch;
}

// The checks and their counts.
struct GateResult {
  std::vector<Check> ordered;  // grouped by metric, requirements before the baseline check
  int failed = 0;
  int gated = 0;  // not only reported
  bool pass() const { return failed == 0; }
};

// Checks the metrics against the requirements and the baseline: one list grouped by metric (in
// the metric order), requirements before the baseline check.
GateResult CheckMetrics(const GateArgs& a, const GatePlan& plan, const json& metrics) {
  std::vector<Check> checks;
  for (const Requirement& r : plan.reqs) checks.push_back(RequirementCheck(r, metrics));
  if (!a.baseline.empty()) {
    for (const MetricInfo& m : kMetrics)
      checks.push_back(BaselineCheck(m, metrics, plan.base, a.max_drop, plan.inc));
  }
  GateResult result;
  for (const MetricInfo& m : kMetrics)
    for (const Check& c : checks)
      if (c.metric == m.key) result.ordered.push_back(c);
  for (const Check& c : result.ordered) {
    result.failed += c.outcome == Outcome::kFail;
    result.gated += c.outcome != Outcome::kInfo;
  }
  return result;
}

// The table of the checks and the verdict on `text`; each failed check on `err`.
void PrintGateTable(const GateArgs& a, const std::string& source, const GateResult& r,
                    std::ostream& text, std::ostream& err) {
  text << "cdkf gate: " << source << ", protocol " << a.protocol << "\n";
  text << " metric           value  requirement / baseline                    delta  result\n";
  for (const Check& c : r.ordered) {
    const MetricInfo& m = *FindMetric(c.metric);
    std::string delta = "-";
    if (std::isfinite(c.delta)) delta = (c.delta > 0 ? "+" : "") + Fmt(c.delta, m.percent);
    char line[256];
    std::snprintf(line, sizeof(line), " %-10s %10s  %-38s %10s  %s\n", c.metric.c_str(),
                  Fmt(c.value, m.percent).c_str(), c.rule.c_str(), delta.c_str(),
                  c.outcome == Outcome::kPass   ? "PASS"
                  : c.outcome == Outcome::kFail ? "FAIL"
                                                : "info");
    text << line;
  }
  text << "gate: " << (r.pass() ? "PASS" : "FAIL") << " (" << (r.gated - r.failed) << " of "
       << r.gated << " checks passed";
  if (r.gated != static_cast<int>(r.ordered.size())) {
    text << ", " << (static_cast<int>(r.ordered.size()) - r.gated) << " reported only";
  }
  text << ")\n";
  for (const Check& c : r.ordered)
    if (c.outcome == Outcome::kFail)
      err << kPrefix << "FAIL " << c.name << ": " << c.message << "\n";
}

// What was gated, for the JSON report.
struct Gated {
  json metrics;
  Evaluated evaluated;
  json run;  // --run: the run's summary
  std::string source;
};

// The JSON report (schema/json/gate.schema.json).
json GateReportJson(const GateArgs& a, const GatePlan& plan, const Gated& g, const GateResult& r) {
  json m = json::object();
  for (const MetricInfo& mi : kMetrics)
    m[mi.key] = g.metrics.contains(mi.key) ? g.metrics[mi.key] : json(nullptr);
  json cj = json::array();
  for (const Check& c : r.ordered) {
    json one = c.details;
    one["name"] = c.name;
    one["kind"] = c.kind;
    one["metric"] = c.metric;
    const MetricInfo* info = FindMetric(c.metric);
    one["value"] = info != nullptr          ? NumberJson(c.value, *info)
                   : std::isfinite(c.value) ? json(c.value)
                                            : json(nullptr);
    one["outcome"] = OutcomeName(c.outcome);
    one["message"] = c.message;
    cj.push_back(one);
  }
  json report = {
      {"pass", r.pass()},
      {"protocol", a.protocol},
      {"evaluated", g.evaluated.ToJson()},
      {"source", g.source},
      {"metrics", m},
      {"checks", cj},
      {"counts", {{"checks", r.ordered.size()}, {"gated", r.gated}, {"failed", r.failed}}}};
  if (a.run_id != 0) report["run"] = g.run;
  if (!a.baseline.empty()) {
    report["baseline"] = {{"file", a.baseline},
                          {"evaluated", plan.base_evaluated.ToJson()},
                          {"max_drop", a.max_drop},
                          {"max_increase", plan.inc.set ? json(plan.inc.Text()) : json(nullptr)}};
  }
  return report;
}

// Prints or writes the JSON report (--json) and writes the JUnit report (--junit). kExitOk, or
// kExitUsage after printing why a file could not be written.
int WriteGateReports(const GateArgs& a, const GatePlan& plan, const Gated& g, const GateResult& r,
                     std::ostream& out, std::ostream& err) {
  if (!a.json.empty()) {
    const json report = GateReportJson(a, plan, g, r);
    if (a.json == "-") {
      out << report.dump() << "\n";
    } else if (Status st = WriteFile("--json", a.json, report.dump(2) + "\n"); !st.ok()) {
      err << kPrefix << st.message() << "\n";
      return kExitUsage;
    }
  }
  if (!a.junit.empty()) {
    if (Status st = WriteFile("--junit", a.junit, JunitXml(r.ordered, a.protocol, g.source));
        !st.ok()) {
      err << kPrefix << st.message() << "\n";
      return kExitUsage;
    }
  }
  return kExitOk;
}

}  // namespace

Result<Requirement> ParseRequirement(const std::string& text) {
  auto bad = [&](const std::string& why) {
    return Status::InvalidArgument("requirement '" + text + "': " + why);
  };
  const std::optional<dataset::Comparison> parts = dataset::SplitComparison(text);
  if (!parts) {
    return bad(
        "no comparison operator (expected METRIC OP NUMBER with OP one of >= <= > < ==, "
        "e.g. samota>=85)");
  }
  std::string metric = parts->left;
  for (char& ch : metric) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (metric.empty()) return bad("no metric before the operator");
  if (!FindMetric(metric))
    return bad("unknown metric '" + metric + "' (one of " + MetricList() + ")");
  const std::string& op = parts->op;
  if (op != ">=" && op != "<=" && op != ">" && op != "<" && op != "==") {
    return bad("unknown operator '" + op + "' (one of >= <= > < ==)");
  }
  const std::string& number = parts->right;
  if (number.empty()) return bad("no number after '" + op + "'");
  char* end = nullptr;
  const double v = std::strtod(number.c_str(), &end);
  if (end != number.c_str() + number.size() || !std::isfinite(v)) {
    return bad("'" + number + "' is not a finite number");
  }
  return Requirement{text, metric, op, v};
}

void RegisterGate(CLI::App& app, GateArgs& a, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "gate",
      "Evaluate and check the metrics against requirements and a baseline (for CI); "
      "exit 0 pass, 1 a check failed, 2 usage or input error");
  cmd->add_option("--labels", a.labels, "Folder of KITTI tracking label files SSSS.txt");
  cmd->add_option("--seqmap", a.seqmap, "Seqmap file: 'SSSS empty FIRST LAST' per line");
  cmd->add_option("--results", a.results, "Folder of tracker result files SSSS.txt");
  cmd->add_option("--protocol", a.protocol,
                  "ab3dmot: evaluate.py as shipped; 3d: every unmatched 3D box is an FP");
  cmd->add_option("--iou", a.iou, "3D IoU threshold of a match (inclusive)");
  cmd->add_option("--class", a.object_class, "Object class: car, pedestrian, cyclist");
  cmd->add_flag("--fixed", a.fixed, "Clear the sticky 'valid' flag and average raw scores");
  cmd->add_option("--run", a.run_id,
                  "Gate the stored evaluation of this cdkf-server run instead of result files");
  AddDdsOptions(cmd, a.service);
  cmd->add_option("--require", a.require,
                  "METRIC OP NUMBER, e.g. 'samota>=85' or 'ids<=120' (repeatable; OP one of "
                  ">= <= > < ==; METRIC a key of cdkf eval --json)");
  cmd->add_option("--require-file", a.require_file,
                  "File of requirements, one per line ('#' starts a comment)");
  cmd->add_option("--baseline", a.baseline,
                  "Baseline summary: cdkf eval --json, cdkf gate --json or cdkf summary --json "
                  "output");
  cmd->add_flag("--allow-mismatch,--allow-different-data", a.allow_mismatch,
                "Compare with a --baseline evaluated another way or on other data (protocol, "
                "IoU, class, sequences, frames or ground-truth boxes per sequence), with a "
                "warning; without it that exits 2");
  cmd->add_option("--max-drop", a.max_drop,
                  "Percentage points a percentage metric may get worse than the baseline");
  cmd->add_option("--max-increase", a.max_increase,
                  "How much ids, frag, fp and fn may rise over the baseline: N (count) or N% "
                  "(default: report only)");
  cmd->add_option("--junit", a.junit, "Write a JUnit XML report here");
  cmd->add_flag("--check", a.check_only,
                "Only check the requirements and the baseline file (exit 0, or 2 naming what is "
                "wrong), without evaluating: for a script that checks before it tracks");
  cmd->add_option("--json", a.json,
                  "Print the JSON report (schema/json/gate.schema.json) instead of the table, or "
                  "write it to FILE with --json FILE (the table is then printed too)")
      ->expected(0, 1)
      ->default_str("-");
  cmd->callback([&a, &exit_code]() { exit_code = RunGate(a, std::cout, std::cerr); });
}

// Reads the requirements and the baseline, evaluates (result files or a stored run), checks the
// metrics and prints and writes the reports.
int RunGate(const GateArgs& a, std::ostream& out, std::ostream& err) {
  const std::optional<GatePlan> plan = ReadGatePlan(a, err);
  if (!plan) return kExitUsage;
  if (a.check_only) {  // docker/entrypoint.sh evaluate: before tracking, not after
    out << "cdkf gate: the requirements and the baseline are valid (--check: nothing evaluated)\n";
    return kExitOk;
  }
  Gated g;
  const int rc = a.run_id != 0 ? FetchRun(a, &g.metrics, &g.evaluated, &g.run, &g.source, err)
                               : EvaluateFiles(a, &g.metrics, &g.evaluated, &g.source, err);
  if (rc != kExitOk) return rc;
  if (!BaselineComparable(a, *plan, g.evaluated, err)) return kExitUsage;
  const GateResult result = CheckMetrics(a, *plan, g.metrics);
  // With the JSON report on stdout (--json alone), the table goes to stderr.
  PrintGateTable(a, g.source, result, a.json == "-" ? err : out, err);
  if (int code = WriteGateReports(a, *plan, g, result, out, err); code != kExitOk) return code;
  return result.pass() ? 0 : 1;
}

}  // namespace cdkf::client
