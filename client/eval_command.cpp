// cdkf eval: AB3DMOT-conformant evaluation of tracker result files.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/coverage.h"
#include "cdkf/eval/trackeval.h"
#include "cdkf/eval/tracking_eval.h"
#include "commands.h"
#include "offline.h"
#include "parallel.h"
#include "table.h"

namespace cdkf::client {

namespace {

double Percent(double fraction) { return dataset::PercentOfPrinted(fraction); }

std::string Fixed2(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

// The metric families of --metrics.
struct Families {
  bool ab3dmot = false, hota = false, identity = false;
};

// InvalidArgument naming the unknown family or an empty list.
Result<Families> ParseFamilies(const std::string& list) {
  Families f;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t end = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, end - start);
    if (name == "ab3dmot") {
      f.ab3dmot = true;
    } else if (name == "hota") {
      f.hota = true;
    } else if (name == "identity") {
      f.identity = true;
    } else {
      return Status::InvalidArgument("--metrics: unknown metrics '" + name +
                                     "' (expected ab3dmot, hota, identity, comma-separated)");
    }
    start = end + 1;
  }
  return f;
}

// One class's evaluation.
struct ClassEvaluation {
  std::string name;
  eval::EvalSummary summary;         // when ab3dmot is asked for
  eval::CoverageSummary coverage;    // when ab3dmot is asked for
  eval::TrackEvalSummary trackeval;  // when hota or identity is
};

// Its JSON: the summary (SummaryToJson) and the localization coverage, TrackEval's metrics.
nlohmann::json ClassJson(const ClassEvaluation& e, const Families& f, bool per_recall,
                         bool per_alpha) {
  nlohmann::json j = nlohmann::json::object();
  if (f.ab3dmot) {
    j = dataset::SummaryToJson(e.summary, per_recall);
    // Percentages like the other metrics. Added here, not in SummaryToJson: that is also the
    // layout of the evaluations the server stores.
    j["coverage"] = dataset::PercentJson(e.coverage.coverage);
    j["mean_best_iou"] = dataset::PercentJson(e.coverage.mean_best_iou);
    j["coverage_gt"] = e.coverage.num_gt;
  }
  j.update(dataset::TrackEvalToJson(e.trackeval, f.hota, f.identity, per_alpha));
  return j;
}

}  // namespace

Result<EvalSequences> ReadEvalSequences(const std::string& labels, const std::string& results,
                                        const std::string& seqmap_path, std::ostream& warnings,
                                        int jobs) {
  namespace fs = std::filesystem;
  CDKF_ASSIGN_OR_RETURN(const std::vector<dataset::SeqmapEntry> seqmap,
                        dataset::ReadSeqmap(seqmap_path));
  struct Read {
    Status status;
    bool missing_results = false;
    std::string result_path;
    eval::SequenceData data;
  };
  std::vector<Read> read(seqmap.size());
  ParallelFor(seqmap.size(), ResolveJobs(jobs), [&](size_t q) {
    const dataset::SeqmapEntry& e = seqmap[q];
    Read& r = read[q];
    r.data.name = e.name;
    r.data.num_frames = e.num_frames();
    const std::string label_path = (fs::path(labels) / (e.name + ".txt")).string();
    Result<std::vector<eval::TrackingObject>> gt =
        dataset::ReadTrackingFile(label_path, dataset::TrackingFileKind::kLabels);
    if (!gt.ok()) {
      r.status = gt.status();
      return;
    }
    r.data.ground_truth = std::move(*gt);
    r.result_path = (fs::path(results) / (e.name + ".txt")).string();
    r.missing_results = !fs::exists(r.result_path);
    Result<std::vector<eval::TrackingObject>> res =
        dataset::ReadTrackingFile(r.result_path, dataset::TrackingFileKind::kResults);
    if (!res.ok()) {
      r.status = res.status();
      return;
    }
    r.data.results = std::move(*res);
  });
  EvalSequences out;
  for (size_t q = 0; q < seqmap.size(); ++q) {
    Read& r = read[q];
    if (!r.status.ok() && r.result_path.empty()) return r.status;  // its label file
    if (r.missing_results) {
      warnings << "cdkf eval: warning: " << r.result_path << " is missing; sequence "
               << seqmap[q].name << " has no tracks\n";
    }
    if (!r.status.ok()) return r.status;
    out.frames += r.data.num_frames;
    out.sequences.push_back(std::move(r.data));
  }
  return out;
}

namespace {

// The classes: as asked, else each one a result box has (a tracker's output names its class),
// car when none has.
std::vector<std::string> ClassesToEvaluate(const EvalArgs& args,
                                           const std::vector<eval::SequenceData>& sequences) {
  std::vector<std::string> classes = args.classes;
  if (!classes.empty()) return classes;
  for (const char* c : {"car", "pedestrian", "cyclist"}) {
    bool present = false;
    for (const eval::SequenceData& sd : sequences)
      for (const eval::TrackingObject& o : sd.results) present = present || o.type == c;
    if (present) classes.push_back(c);
  }
  if (classes.empty()) classes.push_back("car");
  return classes;
}

// The ground-truth boxes of class `c` in the evaluated frames.
int64_t GroundTruthBoxes(const std::vector<eval::SequenceData>& sequences, const std::string& c) {
  int64_t num_gt = 0;
  for (const eval::SequenceData& sd : sequences)
    for (const eval::TrackingObject& o : sd.ground_truth)
      num_gt += o.type == c && o.frame >= 0 && o.frame < sd.num_frames;
  return num_gt;
}

// Evaluates class `c` with the families asked for: AB3DMOT's metrics and the localization
// coverage (what an ideal association could reach with these boxes), TrackEval's. nullopt when
// the class has no ground-truth box (not evaluated, not zero: a warning says so); an error
// status when an evaluation fails.
Result<std::optional<ClassEvaluation>> EvaluateClass(
    const std::vector<eval::SequenceData>& sequences, eval::EvalOptions options,
    const Families& fam, const std::string& c, int jobs, std::ostream& err) {
  options.object_class = c;
  ClassEvaluation e;
  e.name = c;
  // AB3DMOT's metrics, the coverage and TrackEval's are independent: on `jobs` threads; AB3DMOT's
  // evaluation also spreads its sequences over them.
  if (jobs > 1) {
    options.parallel_for = [jobs](size_t n, const std::function<void(size_t)>& work) {
      ParallelFor(n, jobs, work);
    };
  }
  Status tracking = Status::Ok(), coverage = Status::Ok(), trackeval = Status::Ok();
  eval::TrackEvalSplit split;
  std::vector<std::function<void()>> tasks;
  if (fam.ab3dmot) {
    tasks.push_back([&] {
      Result<eval::EvalSummary> r = eval::EvaluateTracking(sequences, options);
      if (r.ok()) e.summary = std::move(*r);
      tracking = r.status();
    });
    tasks.push_back([&] {
      Result<eval::CoverageSummary> r = eval::EvaluateCoverage(sequences, options);
      if (r.ok()) e.coverage = std::move(*r);
      coverage = r.status();
    });
  }
  if (fam.hota || fam.identity) {
    tasks.push_back([&] {
      eval::TrackEvalOptions te;
      te.object_class = c;
      te.hota = fam.hota;
      te.identity = fam.identity;
      te.clear = false;
      Result<eval::TrackEvalSplit> r = eval::EvaluateTrackEval(sequences, te);
      if (r.ok()) split = std::move(*r);
      trackeval = r.status();
    });
  }
  ParallelFor(tasks.size(), jobs, [&](size_t i) { tasks[i](); });
  CDKF_RETURN_IF_ERROR(tracking);
  CDKF_RETURN_IF_ERROR(coverage);
  CDKF_RETURN_IF_ERROR(trackeval);
  int64_t num_gt = 0;
  if (fam.ab3dmot) {
    num_gt = e.coverage.num_gt;
    if (e.summary.dropped_result_boxes > 0 && num_gt > 0) {
      err << "cdkf eval: warning: " << e.summary.dropped_result_boxes << " " << c
          << " result boxes lie in frames past the last evaluated frame and were not matched\n";
    }
  }
  if (fam.hota || fam.identity) {
    if (!fam.ab3dmot) num_gt += GroundTruthBoxes(sequences, c);
    e.trackeval = split.overall;
  }
  if (num_gt == 0) {
    err << "cdkf eval: warning: class " << c
        << " has no ground-truth box in these sequences: not evaluated\n";
    return std::optional<ClassEvaluation>();
  }
  return std::optional<ClassEvaluation>(std::move(e));
}

// What an evaluation printed: the classes evaluated and the data's size.
struct Evaluated {
  std::vector<ClassEvaluation> by_class;
  std::string class_list;  // their names, comma-separated
  size_t sequences = 0;
  int64_t frames = 0;
};

// schema/json/eval.schema.json: what was evaluated at the top level, the metrics (of one class,
// or the mean of several) under "metrics", each class's under classes.<class>.metrics.
nlohmann::json EvalJson(const EvalArgs& args, const Families& fam, const Evaluated& ev) {
  std::vector<nlohmann::json> per_class;
  for (const ClassEvaluation& e : ev.by_class)
    per_class.push_back(ClassJson(e, fam, args.per_recall, args.per_recall));
  nlohmann::json j = {
      {"metrics", per_class.size() == 1 ? per_class[0] : dataset::MeanOverClasses(per_class)}};
  if (per_class.size() > 1) {
    j["classes"] = nlohmann::json::object();
    for (size_t i = 0; i < ev.by_class.size(); ++i) {
      j["classes"][ev.by_class[i].name] = {{"metrics", per_class[i]}};
    }
  }
  j["protocol"] = args.protocol;
  j["class"] = ev.class_list;
  j["iou"] = args.iou;
  j["fixed"] = args.fixed;
  j["metric_families"] = args.metrics;
  j["sequences"] = ev.sequences;
  j["frames"] = ev.frames;
  return j;
}

// The table every command prints (client/table.h): a row per class and, with several, their
// mean.
Table MetricsTable(const Families& fam, const Evaluated& ev) {
  const bool several = ev.by_class.size() > 1;
  std::vector<Table::Column> columns;
  if (several) columns.push_back({"class", true});
  for (const Table::Column& c : MetricColumns()) columns.push_back(c);
  Table table(columns);
  auto row = [&](const std::string& name, const nlohmann::json& m) {
    std::vector<std::string> cells;
    if (several) cells.push_back(name);
    for (std::string& c : MetricCells(m)) cells.push_back(std::move(c));
    table.Add(std::move(cells));
  };
  std::vector<nlohmann::json> per_class;
  for (const ClassEvaluation& e : ev.by_class) {
    per_class.push_back(ClassJson(e, fam, false, false));
    row(e.name, per_class.back());
  }
  if (several) row("mean", dataset::MeanOverClasses(per_class));
  return table;
}

// The notes under the table: where the counts are taken, each class's coverage, what
// TrackEval's metrics are.
void PrintEvalNotes(const EvalArgs& args, const Families& fam, const Evaluated& ev,
                    std::ostream& out) {
  const bool several = ev.by_class.size() > 1;
  if (fam.ab3dmot) {
    out << "(percentages; MOTA, MOTP, MT, ML, IDS, FRAG, TP, FP, FN at the best threshold";
    if (several) {
      out << " of each class; mean: percentages averaged over the classes, counts summed)\n";
    } else {
      out << " " << ev.by_class[0].summary.best.threshold << ")\n";
    }
    for (const ClassEvaluation& e : ev.by_class) {
      const eval::CoverageSummary& c = e.coverage;
      out << (several ? e.name + " " : std::string()) << "coverage " << Fixed2(Percent(c.coverage))
          << " % (" << c.covered << " of " << c.num_gt
          << " ground-truth boxes have a result box with 3D IoU >= " << args.iou
          << ", any id or score), mean best IoU " << Fixed2(Percent(c.mean_best_iou)) << " %\n";
    }
  }
  if (fam.hota || fam.identity) {
    out << "(TrackEval's definitions on 3D IoU, every box of the class, no score threshold:"
        << (fam.hota ? " HOTA, DetA, AssA, LocA averaged over alpha = 0.05 ... 0.95;" : "")
        << (fam.identity ? " IDF1 at IoU >= 0.5;" : "") << " --iou does not apply)\n";
  }
}

// --per-recall with hota: HOTA, DetA, AssA, LocA at each alpha, per class.
void PrintHotaPerAlpha(const Evaluated& ev, std::ostream& out) {
  const bool several = ev.by_class.size() > 1;
  const eval::PerAlpha alphas = eval::HotaAlphas();
  char line[512];
  for (const ClassEvaluation& e : ev.by_class) {
    const eval::HotaMetrics& h = e.trackeval.hota;
    out << "\nHOTA per alpha" << (several ? " of " + e.name : std::string()) << "\n";
    out << " alpha    HOTA    DetA    AssA    LocA\n";
    for (int a = 0; a < eval::kNumAlphas; ++a) {
      std::snprintf(line, sizeof(line), "%6.2f %7s %7s %7s %7s\n", alphas[a],
                    Fixed2(Percent(h.hota[a])).c_str(), Fixed2(Percent(h.det_a[a])).c_str(),
                    Fixed2(Percent(h.ass_a[a])).c_str(), Fixed2(Percent(h.loc_a[a])).c_str());
      out << line;
    }
  }
}

// --per-recall with ab3dmot: the recall sweep's passes, per class.
void PrintRecallSweep(const Evaluated& ev, const eval::EvalOptions& options, std::ostream& out) {
  const bool several = ev.by_class.size() > 1;
  char line[512];
  for (const ClassEvaluation& e : ev.by_class) {
    const eval::EvalSummary& s = e.summary;
    out << "\nrecall sweep" << (several ? " of " + e.name : std::string()) << " (" << s.sweep.size()
        << " of " << (options.num_sample_points - 1) << " recall points reached)\n";
    out << " threshold   recall   sMOTA    MOTA    MOTP       TP       FP       FN     IDS"
           "  Recall    Prec      MT      ML    FRAG\n";
    for (const auto& m : s.sweep) {
      std::snprintf(line, sizeof(line),
                    "%10f %8f %7s %7s %7s %8lld %8lld %8lld %7lld %7s %7s %7s %7s %7lld\n",
                    m.threshold, m.recall_point, Fixed2(Percent(m.smota)).c_str(),
                    Fixed2(Percent(m.mota)).c_str(), Fixed2(Percent(m.motp)).c_str(),
                    static_cast<long long>(m.tp), static_cast<long long>(m.fp),
                    static_cast<long long>(m.fn), static_cast<long long>(m.ids),
                    Fixed2(Percent(m.recall)).c_str(), Fixed2(Percent(m.precision)).c_str(),
                    Fixed2(Percent(m.mt)).c_str(), Fixed2(Percent(m.ml)).c_str(),
                    static_cast<long long>(m.frag));
      out << line;
    }
  }
}

// The metrics as text: the heading, the table (or CSV) and its notes, with --per-recall the
// per-alpha and recall sweep tables.
void PrintEvalTable(const EvalArgs& args, const Families& fam, const eval::EvalOptions& options,
                    const Evaluated& ev, std::ostream& out) {
  const Table table = MetricsTable(fam, ev);
  if (args.csv) {
    table.PrintCsv(out);
    return;
  }
  const bool several = ev.by_class.size() > 1;
  out << "CDKF-Track evaluation: class" << (several ? "es " : " ") << ev.class_list << ", protocol "
      << args.protocol << (args.fixed ? " (fixed)" : "") << ", 3D IoU >= " << args.iou << ", "
      << ev.sequences << " sequences, " << ev.frames << " frames\n";
  table.Print(out);
  PrintEvalNotes(args, fam, ev, out);
  if (args.per_recall && fam.hota) PrintHotaPerAlpha(ev, out);
  if (args.per_recall && fam.ab3dmot) PrintRecallSweep(ev, options, out);
}

}  // namespace

void RegisterEval(CLI::App& app, EvalArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "eval", "Evaluate tracker results with AB3DMOT's metrics (sAMOTA, AMOTA, AMOTP, MOTA, ...)");
  cmd->add_option("--labels", args.labels, "Folder of KITTI tracking label files SSSS.txt")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--seqmap", args.seqmap, "Seqmap file: 'SSSS empty FIRST LAST' per line")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--results", args.results, "Folder of tracker result files SSSS.txt")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--protocol", args.protocol,
                  "ab3dmot: evaluate.py as shipped; 3d: every unmatched 3D box is an FP")
      ->check(CLI::IsMember({"ab3dmot", "3d"}));
  cmd->add_option("--iou", args.iou, "3D IoU threshold of a match (inclusive)")
      ->check(CLI::Range(1e-9, 1.0));
  cmd->add_option("--class", args.classes,
                  "Object class to evaluate, repeatable (default: each of car, pedestrian, "
                  "cyclist that has a result box); several: each, and their mean")
      ->check(CLI::IsMember({"car", "pedestrian", "cyclist"}));
  cmd->add_flag("--fixed", args.fixed,
                "Clear the sticky 'valid' flag and average raw scores in every pass");
  cmd->add_flag("--json", args.json,
                "Print one JSON object (schema/json/eval.schema.json) instead of a table");
  cmd->add_flag("--csv", args.csv, "Print the metrics table as CSV");
  cmd->add_flag("--per-recall", args.per_recall,
                "Also print the recall sweep (and HOTA, DetA, AssA, LocA per alpha)");
  cmd->add_option("--jobs", args.jobs,
                  "Threads that read the sequences and evaluate the metric families side by side "
                  "(0: the machine's cores); the results are the serial evaluation's")
      ->check(CLI::Range(0, 256));
  cmd->add_option("--metrics", args.metrics,
                  "Metrics, comma-separated: ab3dmot (sAMOTA ... FN), hota (HOTA, DetA, AssA, "
                  "LocA, TrackEval's), identity (IDF1, IDR, IDP at IoU 0.5)")
      ->capture_default_str();
  cmd->callback([&args, &exit_code]() { exit_code = RunEval(args, std::cout, std::cerr); });
}

namespace {

// Evaluates each class of `in` with the metric families asked for (the options in *options).
Result<Evaluated> EvaluateAll(const EvalArgs& args, const EvalSequences& in,
                              eval::EvalOptions* options, Families* fam, std::ostream& warnings) {
  CDKF_ASSIGN_OR_RETURN(*fam, ParseFamilies(args.metrics));
  Evaluated ev;
  ev.sequences = in.sequences.size();
  ev.frames = in.frames;
  Result<eval::Protocol> protocol = eval::ParseProtocol(args.protocol);
  if (!protocol.ok()) return Status::InvalidArgument("--protocol: " + protocol.status().message());
  options->protocol = *protocol;
  if (!(args.iou > 0 && args.iou <= 1)) {  // CLI11 checks the option; a caller of the library not
    return Status::InvalidArgument("--iou: " + std::to_string(args.iou) +
                                   " is not in (0, 1] (a 3D IoU threshold)");
  }
  options->min_iou = args.iou;
  if (args.fixed) options->Fixed();
  for (const std::string& c : args.classes) {
    if (c != "car" && c != "pedestrian" && c != "cyclist") {
      return Status::InvalidArgument("--class: unknown class '" + c +
                                     "' (expected car, pedestrian or cyclist)");
    }
  }
  const std::vector<std::string> classes = ClassesToEvaluate(args, in.sequences);
  for (const std::string& c : classes) {
    if (std::find_if(ev.by_class.begin(), ev.by_class.end(),
                     [&](const ClassEvaluation& e) { return e.name == c; }) != ev.by_class.end()) {
      continue;  // asked twice
    }
    CDKF_ASSIGN_OR_RETURN(
        std::optional<ClassEvaluation> e,
        EvaluateClass(in.sequences, *options, *fam, c, ResolveJobs(args.jobs), warnings));
    if (e) ev.by_class.push_back(std::move(*e));
  }
  if (ev.by_class.empty()) {
    std::string asked;
    for (const std::string& c : classes) asked += (asked.empty() ? "" : ", ") + c;
    return Status::InvalidArgument(
        "nothing to evaluate: the labels have no ground-truth box of class " + asked +
        " (--class picks the classes)");
  }
  for (const ClassEvaluation& e : ev.by_class)
    ev.class_list += (ev.class_list.empty() ? "" : ",") + e.name;
  return ev;
}

}  // namespace

Result<nlohmann::json> EvaluationDocument(const EvalArgs& args, const EvalSequences& in,
                                          std::ostream& warnings) {
  eval::EvalOptions options;
  Families fam;
  CDKF_ASSIGN_OR_RETURN(const Evaluated ev, EvaluateAll(args, in, &options, &fam, warnings));
  return EvalJson(args, fam, ev);
}

// Reads the sequences, evaluates each class with the metric families asked for, and prints the
// metrics (table, CSV or JSON).
int RunEval(const EvalArgs& args, std::ostream& out, std::ostream& err) {
  Result<EvalSequences> in =
      ReadEvalSequences(args.labels, args.results, args.seqmap, err, ResolveJobs(args.jobs));
  if (!in.ok()) {
    err << "cdkf eval: " << in.status().message() << "\n";
    return 2;
  }
  eval::EvalOptions options;
  Families fam;
  Result<Evaluated> ev = EvaluateAll(args, *in, &options, &fam, err);
  if (!ev.ok()) {
    err << "cdkf eval: " << ev.status().message() << "\n";
    return 2;
  }
  if (args.json) {
    out << EvalJson(args, fam, *ev).dump() << "\n";
  } else {
    PrintEvalTable(args, fam, options, *ev, out);
  }
  return 0;
}

}  // namespace cdkf::client
