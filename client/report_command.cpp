// cdkf report: self-contained HTML pages (inline CSS, SVG and script; nothing fetched from a
// network) about stored runs or result folders, with one .svg file per plot for CI artefacts.
//
// One run (cdkf report RUN, or --results DIR):
//   index.html             the run, the summary and per-sequence tables (the worst sequence of
//                          each column marked), the metrics chart, the recall sweeps, HOTA
//                          against alpha, and bird's-eye views of chosen frames
//   player-<seq>.html      the sequence player (report_player.h), one per sequence
//   sweep-<tag>.svg, alpha-<tag>.svg, metrics-<protocol>.svg, bev-<seq>-<frame>.svg
//   summary.json           {"run", "evaluation", "sweep", "hota_alpha"}: a cdkf gate --baseline
//   results/               (stored run) the run's tracks as result files, as cdkf export writes
// Several (cdkf report RUN RUN ..., --results NAME=DIR repeated, or both): index.html compares
// them (metrics side by side, per-sequence deltas with the largest marked, each metric across
// the runs in a chart, the configuration differences, the same frames' views side by side), and
// runs/<n>-<name>/ holds each run's own report as above.
//
// The bird's-eye views (report_scene.h) mark each box by the evaluator's own final pass
// (eval::EvaluateWithMarks with the run's IoU and --protocol): tracked and missed ground truth,
// true and false positive tracks, ID switches. The representatives are what the pipeline itself
// gave its tracker (PerClassPipeline's last_measurements: cdkf track --dump-stages's), from
// tracking each sequence's input frames with the run's configuration.
//
// Where the inputs come from: a stored run is drawn from the frames the server stored (every
// agent's detections and pose, the ground truth), read from the database file (--db) or paged
// from cdkf-server (History::Inputs); --det and --labels draw other inputs, and result folders
// take them with --seqmap.
// The output depends only on the inputs (no clock), so the same inputs give the same bytes.
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "commands.h"
#include "history.h"
#include "report_pages.h"
#include "report_run.h"
#include "rpc.h"
#include "service_util.h"

namespace cdkf::client {

namespace fs = std::filesystem;
using namespace report;  // NOLINT: the report's parts

void RegisterReport(CLI::App& app, ReportArgs& a, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Write self-contained HTML pages with SVG plots and sequence players of a run (cdkf "
      "report RUN, or --results DIR), or a page comparing several (cdkf report RUN RUN, "
      "--results NAME=DIR repeated)");
  cmd->add_option("runs", a.runs, "Run ids on cdkf-server or in --db (several: a comparison)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", a.out, "Output folder (index.html and one .svg per plot)")->required();
  cmd->add_option("--results", a.results,
                  "Offline: a folder of tracker result files SSSS.txt, as NAME=DIR or DIR "
                  "(repeatable: several are compared)");
  cmd->add_option("--det", a.det,
                  "Agent detections NAME=DIR in the ego frame (repeatable; ego first), drawn "
                  "and fused for the views (a run read from --db uses its stored inputs)");
  cmd->add_option("--labels", a.labels,
                  "Ground-truth label folder (marks the boxes; needed for the recall sweep)");
  cmd->add_option("--seqmap", a.seqmap, "Seqmap file (the one the runs were submitted with)");
  cmd->add_option("--preset", a.preset,
                  "Preset whose pipeline draws the representatives (default: the run's stored "
                  "configuration, offline cdkf)");
  cmd->add_option("--config", a.config, "JSON tracker configuration (overrides --preset)");
  cmd->add_option("--iou", a.iou, "Offline: 3D IoU threshold of a match");
  cmd->add_option("--protocol", a.protocol,
                  "The protocol whose matching marks the boxes: 3d (default) or ab3dmot");
  cmd->add_option("--frames", a.frames,
                  "Frames for bird's-eye views: SEQ:FRAME,SEQ:FRAME (default: the middle frame of "
                  "each of the first four sequences)");
  cmd->add_flag("!--no-players", a.players, "Leave out the sequence players");
  cmd->add_option("--title", a.title, "Page title");
  AddDdsOptions(cmd, a.service);
  AddDbOption(cmd, a.service);
  cmd->callback([&a, &exit_code]() { exit_code = RunReport(a, std::cout, std::cerr); });
}

int RunReport(const ReportArgs& a, std::ostream& out, std::ostream& err) {
  // Arguments first.
  if (a.out.empty()) {
    err << kPrefix << "--out is required\n";
    return kExitUsage;
  }
  if (a.runs.empty() && a.results.empty()) {
    err << kPrefix
        << "give a RUN (from cdkf-server or --db), several to compare, or --results "
           "DIR (offline)\n";
    return kExitUsage;
  }
  const bool offline = !a.results.empty();
  if (offline && (a.labels.empty() || a.seqmap.empty())) {
    err << kPrefix << "--results needs --labels and --seqmap\n";
    return kExitUsage;
  }
  for (const auto& [opt, dir] : {std::pair<const char*, std::string>{"--labels", a.labels}}) {
    if (!dir.empty() && !fs::is_directory(dir)) {
      err << kPrefix << opt << " " << dir << ": not a directory\n";
      return kExitUsage;
    }
  }
  std::set<std::string> names;
  for (const std::string& r : a.results) {
    const auto [name, dir] = NamedFolder(r);
    if (!fs::is_directory(dir)) {
      err << kPrefix << "--results " << r << ": " << dir << " is not a directory\n";
      return kExitUsage;
    }
    if (!names.insert(name).second) {
      err << kPrefix << "--results " << r << ": the name '" << name
          << "' is given twice (name them NAME=DIR)\n";
      return kExitUsage;
    }
  }
  if (!(a.iou > 0 && a.iou <= 1)) {
    err << kPrefix << "--iou " << a.iou << ": expected a value in (0, 1]\n";
    return kExitUsage;
  }
  Result<eval::Protocol> protocol = eval::ParseProtocol(a.protocol);
  if (!protocol.ok()) {
    err << kPrefix << "--protocol: " << protocol.status().message() << "\n";
    return kExitUsage;
  }
  Result<std::vector<AgentInput>> agents = ParseAgents(a.det);
  if (!agents.ok()) {
    err << kPrefix << agents.status().message() << "\n";
    return kExitUsage;
  }
  std::vector<dataset::SeqmapEntry> seqmap;
  if (!a.seqmap.empty()) {
    auto s = dataset::ReadSeqmap(a.seqmap);
    if (!s.ok()) {
      err << kPrefix << s.status().message() << "\n";
      return kExitUsage;
    }
    seqmap = *s;
  }
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec || !fs::is_directory(a.out)) {
    err << kPrefix << "--out " << a.out << ": cannot create: " << ec.message() << "\n";
    return kExitUsage;
  }
  const bool compare = a.runs.size() + a.results.size() > 1;
  const fs::path out_dir(a.out);

  // The runs.
  std::vector<ReportRun> runs;
  std::unique_ptr<History> history;
  if (!a.runs.empty()) {
    int code = kExitOk;
    history = OpenHistory(a.service, err, "report", &code);
    if (!history) return code;
  }
  auto fail = [&](const Status& st) {
    err << kPrefix << st.message() << "\n";
    return kExitUsage;
  };
  for (int64_t id : a.runs) {
    ReportRun run;
    run.run_id = id;
    run.folder = "runs/" + std::to_string(runs.size() + 1) + "-run-" + std::to_string(id);
    const fs::path dir = compare ? out_dir / run.folder : out_dir;
    run.results_dir = (dir / "results").string();
    std::vector<std::string> sequences;
    if (int rc = FetchRun(*history, id, run.results_dir, &run, &sequences, err); rc != kExitOk) {
      return rc;
    }
    run.name = "run " + std::to_string(id) + " " + run.run.value("name", "");
    run.have_seqmap = !seqmap.empty();
    if (Status st = ReadResults(seqmap, sequences, &run); !st.ok()) return fail(st);
    // The run's own stored inputs (from the database file or the server), unless --det or
    // --labels name others; a store without them (or an earlier server) leaves the options'.
    bool stored = false;
    if (a.det.empty() && a.labels.empty()) {
      std::vector<storage::FrameInput> inputs;
      Status got = Status::Ok();
      for (const Sequence& s : run.seqs) {
        Result<std::vector<storage::FrameInput>> frames = history->Inputs(id, s.entry.name);
        if (!frames.ok()) {
          got = frames.status();
          break;
        }
        for (storage::FrameInput& f : *frames) inputs.push_back(std::move(f));
      }
      if (got.ok()) {
        if (Status st = UseStoredInputs(std::move(inputs), &run); !st.ok()) return fail(st);
        stored = true;
      } else {
        err << kPrefix << "warning: run " << id << "'s stored inputs: " << got.message()
            << "; its page has no ground truth or detections (give --det, --labels, --seqmap)\n";
      }
    }
    if (!stored) {
      if (Status st = ReadOptionInputs(a, *agents, &run); !st.ok()) return fail(st);
    }
    if (Status st = ChooseParams(a, &run, err); !st.ok()) return fail(st);
    runs.push_back(std::move(run));
  }
  for (const std::string& spec : a.results) {
    ReportRun run;
    const auto [name, dir] = NamedFolder(spec);
    run.name = name;
    run.folder = "runs/" + std::to_string(runs.size() + 1) + "-" + Slug(name);
    run.results_dir = dir;
    run.have_seqmap = true;
    if (Status st = ReadResults(seqmap, {}, &run); !st.ok()) return fail(st);
    if (Status st = ReadOptionInputs(a, *agents, &run); !st.ok()) return fail(st);
    if (Status st = ChooseParams(a, &run, err); !st.ok()) return fail(st);
    runs.push_back(std::move(run));
  }
  for (ReportRun& run : runs) {
    if (Status st = Analyse(a, *protocol, &run, err); !st.ok()) return fail(st);
  }
  Result<std::vector<FrameRef>> frames = ParseFrames(a.frames, runs[0].seqs);
  if (!frames.ok()) return fail(frames.status());

  // The pages.
  size_t plots = 0;
  if (!compare) {
    ReportRun& run = runs[0];
    const std::string title = !a.title.empty() ? a.title
                              : run.run_id != 0
                                  ? "CDKF-Track report: run " + std::to_string(run.run_id) + " '" +
                                        run.run.value("name", "") + "'"
                                  : "CDKF-Track report: " + run.results_dir;
    run.name.clear();
    Output o{out_dir, {}};
    if (Status st = WriteRunPage(a, run, *frames, title, "", &o); !st.ok()) return fail(st);
    plots = o.svgs.size();
  } else {
    for (const ReportRun& run : runs) {
      Output o{out_dir / run.folder, {}};
      fs::create_directories(o.dir, ec);
      if (Status st = WriteRunPage(a, run, *frames, "CDKF-Track report: " + run.name,
                                   "../../index.html", &o);
          !st.ok()) {
        return fail(st);
      }
      plots += o.svgs.size();
    }
    std::string names_list;
    for (const ReportRun& r : runs) names_list += (names_list.empty() ? "" : ", ") + r.name;
    Output o{out_dir, {}};
    if (Status st = WriteComparePage(
            a, runs, *frames, !a.title.empty() ? a.title : "CDKF-Track comparison: " + names_list,
            &o);
        !st.ok()) {
      return fail(st);
    }
    plots += o.svgs.size();
  }
  out << "cdkf report: " << runs.size() << (runs.size() == 1 ? " run, " : " runs compared, ")
      << runs[0].seqs.size() << " sequences, " << plots << " plots -> "
      << (out_dir / "index.html").string() << "\n";
  return kExitOk;
}

}  // namespace cdkf::client
