// cdkf eval: AB3DMOT-conformant evaluation of tracker result files.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/coverage.h"
#include "cdkf/eval/tracking_eval.h"
#include "commands.h"

namespace cdkf::client {

namespace {

double Percent(double fraction) { return dataset::PercentOfPrinted(fraction); }

std::string Fixed2(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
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
  cmd->add_option("--class", args.object_class, "Object class")
      ->check(CLI::IsMember({"car", "pedestrian", "cyclist"}));
  cmd->add_flag("--fixed", args.fixed,
                "Clear the sticky 'valid' flag and average raw scores in every pass");
  cmd->add_flag("--json", args.json, "Print one JSON object instead of a table");
  cmd->add_flag("--per-recall", args.per_recall, "Also print the recall sweep");
  cmd->callback([&args, &exit_code]() { exit_code = RunEval(args, std::cout, std::cerr); });
}

int RunEval(const EvalArgs& args, std::ostream& out, std::ostream& err) {
  namespace fs = std::filesystem;
  Result<std::vector<dataset::SeqmapEntry>> seqmap = dataset::ReadSeqmap(args.seqmap);
  if (!seqmap.ok()) {
    err << "cdkf eval: " << seqmap.status().message() << "\n";
    return 2;
  }
  std::vector<eval::SequenceData> sequences;
  int64_t frames = 0;
  for (const dataset::SeqmapEntry& e : *seqmap) {
    eval::SequenceData s;
    s.name = e.name;
    s.num_frames = e.num_frames();
    frames += s.num_frames;
    const std::string label_path = (fs::path(args.labels) / (e.name + ".txt")).string();
    auto gt = dataset::ReadTrackingFile(label_path, dataset::TrackingFileKind::kLabels);
    if (!gt.ok()) {
      err << "cdkf eval: " << gt.status().message() << "\n";
      return 2;
    }
    const std::string result_path = (fs::path(args.results) / (e.name + ".txt")).string();
    if (!fs::exists(result_path)) {
      err << "cdkf eval: warning: " << result_path << " is missing; sequence " << e.name
          << " has no tracks\n";
    }
    auto res = dataset::ReadTrackingFile(result_path, dataset::TrackingFileKind::kResults);
    if (!res.ok()) {
      err << "cdkf eval: " << res.status().message() << "\n";
      return 2;
    }
    s.ground_truth = std::move(*gt);
    s.results = std::move(*res);
    sequences.push_back(std::move(s));
  }

  eval::EvalOptions options;
  Result<eval::Protocol> protocol = eval::ParseProtocol(args.protocol);
  if (!protocol.ok()) {
    err << "cdkf eval: --protocol: " << protocol.status().message() << "\n";
    return 2;
  }
  options.protocol = *protocol;
  options.min_iou = args.iou;
  options.object_class = args.object_class;
  if (args.fixed) options.Fixed();
  Result<eval::EvalSummary> summary = eval::EvaluateTracking(sequences, options);
  if (!summary.ok()) {
    err << "cdkf eval: " << summary.status().message() << "\n";
    return 2;
  }
  // Localization coverage: what an ideal association could reach with these boxes.
  Result<eval::CoverageSummary> coverage = eval::EvaluateCoverage(sequences, options);
  if (!coverage.ok()) {
    err << "cdkf eval: " << coverage.status().message() << "\n";
    return 2;
  }
  const eval::CoverageSummary& c = *coverage;
  const eval::EvalSummary& s = *summary;
  const eval::PassMetrics& b = s.best;
  if (s.dropped_result_boxes > 0) {
    err << "cdkf eval: warning: " << s.dropped_result_boxes
        << " result boxes lie in frames past the last evaluated frame and were not matched\n";
  }

  if (args.json) {
    nlohmann::json j = dataset::SummaryToJson(s, args.per_recall);
    j["protocol"] = args.protocol;
    j["class"] = args.object_class;
    j["iou"] = args.iou;
    j["fixed"] = args.fixed;
    j["sequences"] = sequences.size();
    j["frames"] = frames;
    // Percentages like the other metrics. Added here, not in SummaryToJson: that is also the
    // layout of the evaluations the server stores.
    j["coverage"] = dataset::PercentJson(c.coverage);
    j["mean_best_iou"] = dataset::PercentJson(c.mean_best_iou);
    j["coverage_gt"] = c.num_gt;
    out << j.dump() << "\n";
    return 0;
  }

  char line[512];
  out << "CDKF-Track evaluation: class " << args.object_class << ", protocol " << args.protocol
      << (args.fixed ? " (fixed)" : "") << ", 3D IoU >= " << args.iou << ", "
      << sequences.size() << " sequences, " << frames << " frames\n";
  out << " sAMOTA   AMOTA   AMOTP    MOTA    MOTP      MT      ML     IDS    FRAG       TP"
         "       FP       FN\n";
  std::snprintf(line, sizeof(line), "%7s %7s %7s %7s %7s %7s %7s %7lld %7lld %8lld %8lld %8lld\n",
                Fixed2(Percent(s.samota)).c_str(), Fixed2(Percent(s.amota)).c_str(),
                Fixed2(Percent(s.amotp)).c_str(), Fixed2(Percent(b.mota)).c_str(),
                Fixed2(Percent(b.motp)).c_str(), Fixed2(Percent(b.mt)).c_str(),
                Fixed2(Percent(b.ml)).c_str(), static_cast<long long>(b.ids),
                static_cast<long long>(b.frag), static_cast<long long>(b.tp),
                static_cast<long long>(b.fp), static_cast<long long>(b.fn));
  out << line;
  out << "(percentages; MOTA, MOTP, MT, ML, IDS, FRAG, TP, FP, FN at the best threshold "
      << b.threshold << ")\n";
  out << "coverage " << Fixed2(Percent(c.coverage)) << " % (" << c.covered << " of " << c.num_gt
      << " ground-truth boxes have a result box with 3D IoU >= " << args.iou
      << ", any id or score), mean best IoU " << Fixed2(Percent(c.mean_best_iou)) << " %\n";
  if (args.per_recall) {
    out << "\nrecall sweep (" << s.sweep.size() << " of "
        << (options.num_sample_points - 1) << " recall points reached)\n";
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
  return 0;
}

}  // namespace cdkf::client
