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
#include <optional>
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

namespace {

// Checks the options that need no file read: what to report on, --results' folders and names,
// --iou, --protocol. False after printing why.
bool CheckReportOptions(const ReportArgs& a, std::ostream& err) {
  if (a.out.empty()) {
    err << kPrefix << "--out is required\n";
    return false;
  }
  if (a.runs.empty() && a.results.empty()) {
    err << kPrefix
        << "give a RUN (from cdkf-server or --db), several to compare, or --results "
           "DIR (offline)\n";
    return false;
  }
  const bool offline = !a.results.empty();
  if (offline && (a.labels.empty() || a.seqmap.empty())) {
    err << kPrefix << "--results needs --labels and --seqmap\n";
    return false;
  }
  if (!a.labels.empty() && !fs::is_directory(a.labels)) {
    err << kPrefix << "--labels " << a.labels << ": not a directory\n";
    return false;
  }
  std::set<std::string> names;
  for (const std::string& r : a.results) {
    const auto [name, dir] = NamedFolder(r);
    if (!fs::is_directory(dir)) {
      err << kPrefix << "--results " << r << ": " << dir << " is not a directory\n";
      return false;
    }
    if (!names.insert(name).second) {
      err << kPrefix << "--results " << r << ": the name '" << name
          << "' is given twice (name them NAME=DIR)\n";
      return false;
    }
  }
  if (!(a.iou > 0 && a.iou <= 1)) {
    err << kPrefix << "--iou " << a.iou << ": expected a value in (0, 1]\n";
    return false;
  }
  return true;
}

// What the options read: the protocol, the agents of --det and the seqmap (empty without
// --seqmap).
struct ReportInputs {
  eval::Protocol protocol;
  std::vector<AgentInput> agents;
  std::vector<dataset::SeqmapEntry> seqmap;
};

// Reads --protocol, --det and --seqmap and creates --out. nullopt after printing why.
std::optional<ReportInputs> ReadReportInputs(const ReportArgs& a, std::ostream& err) {
  ReportInputs in;
  Result<eval::Protocol> protocol = eval::ParseProtocol(a.protocol);
  if (!protocol.ok()) {
    err << kPrefix << "--protocol: " << protocol.status().message() << "\n";
    return std::nullopt;
  }
  in.protocol = *protocol;
  Result<std::vector<AgentInput>> agents = ParseAgents(a.det);
  if (!agents.ok()) {
    err << kPrefix << agents.status().message() << "\n";
    return std::nullopt;
  }
  in.agents = std::move(*agents);
  if (!a.seqmap.empty()) {
    auto s = dataset::ReadSeqmap(a.seqmap);
    if (!s.ok()) {
      err << kPrefix << s.status().message() << "\n";
      return std::nullopt;
    }
    in.seqmap = *s;
  }
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec || !fs::is_directory(a.out)) {
    err << kPrefix << "--out " << a.out << ": cannot create: " << ec.message() << "\n";
    return std::nullopt;
  }
  return in;
}

// Draws a stored run from its own stored inputs (from the database file or the server), all its
// sequences'. False with a warning when the store has none (or is an earlier server): the run is
// then drawn from the options' inputs.
Result<bool> UseRunInputs(History& history, int64_t id, ReportRun* run, std::ostream& err) {
  std::vector<storage::FrameInput> inputs;
  for (const Sequence& s : run->seqs) {
    Result<std::vector<storage::FrameInput>> frames = history.Inputs(id, s.entry.name);
    if (!frames.ok()) {
      err << kPrefix << "warning: run " << id << "'s stored inputs: " << frames.status().message()
          << "; its page has no ground truth or detections (give --det, --labels, --seqmap)\n";
      return false;
    }
    for (storage::FrameInput& f : *frames) inputs.push_back(std::move(f));
  }
  CDKF_RETURN_IF_ERROR(UseStoredInputs(std::move(inputs), run));
  return true;
}

// Loads stored run `id` into *run: its summary and tracks (as result files under its folder),
// its inputs (its own stored ones unless --det or --labels name others) and the pipeline
// parameters that draw it. The exit code: FetchRun's, kExitUsage after printing why.
int LoadStoredRun(const ReportArgs& a, const ReportInputs& in, History& history, int64_t id,
                  const fs::path& dir, ReportRun* run, std::ostream& err) {
  run->run_id = id;
  run->results_dir = (dir / "results").string();
  std::vector<std::string> sequences;
  if (int rc = FetchRun(history, id, run->results_dir, run, &sequences, err); rc != kExitOk) {
    return rc;
  }
  run->name = "run " + std::to_string(id) + " " + run->run.value("name", "");
  run->have_seqmap = !in.seqmap.empty();
  Status st = ReadResults(in.seqmap, sequences, run);
  bool stored = false;
  if (st.ok() && a.det.empty() && a.labels.empty()) {
    Result<bool> used = UseRunInputs(history, id, run, err);
    if (used.ok()) stored = *used;
    st = used.status();
  }
  if (st.ok() && !stored) st = ReadOptionInputs(a, in.agents, run);
  if (st.ok()) st = ChooseParams(a, run, err);
  if (!st.ok()) {
    err << kPrefix << st.message() << "\n";
    return kExitUsage;
  }
  return kExitOk;
}

// Loads the result folder of --results `spec` ([NAME=]DIR) into *run, with the options' inputs.
Status LoadResultsRun(const ReportArgs& a, const ReportInputs& in, const std::string& spec,
                      size_t index, ReportRun* run, std::ostream& err) {
  const auto [name, dir] = NamedFolder(spec);
  run->name = name;
  run->folder = "runs/" + std::to_string(index + 1) + "-" + Slug(name);
  run->results_dir = dir;
  run->have_seqmap = true;
  CDKF_RETURN_IF_ERROR(ReadResults(in.seqmap, {}, run));
  CDKF_RETURN_IF_ERROR(ReadOptionInputs(a, in.agents, run));
  return ChooseParams(a, run, err);
}

// Writes the pages: one run's report in --out, or each run's under its folder and the
// comparison in --out. The number of plots written.
Result<size_t> WritePages(const ReportArgs& a, std::vector<ReportRun>& runs,
                          const std::vector<FrameRef>& frames) {
  const fs::path out_dir(a.out);
  if (runs.size() == 1) {
    ReportRun& run = runs[0];
    const std::string title = !a.title.empty() ? a.title
                              : run.run_id != 0
                                  ? "CDKF-Track report: run " + std::to_string(run.run_id) + " '" +
                                        run.run.value("name", "") + "'"
                                  : "CDKF-Track report: " + run.results_dir;
    run.name.clear();
    Output o{out_dir, {}};
    CDKF_RETURN_IF_ERROR(WriteRunPage(a, run, frames, title, "", &o));
    return o.svgs.size();
  }
  size_t plots = 0;
  std::error_code ec;
  for (const ReportRun& run : runs) {
    Output o{out_dir / run.folder, {}};
    fs::create_directories(o.dir, ec);
    CDKF_RETURN_IF_ERROR(
        WriteRunPage(a, run, frames, "CDKF-Track report: " + run.name, "../../index.html", &o));
    plots += o.svgs.size();
  }
  std::string names_list;
  for (const ReportRun& r : runs) names_list += (names_list.empty() ? "" : ", ") + r.name;
  Output o{out_dir, {}};
  CDKF_RETURN_IF_ERROR(WriteComparePage(
      a, runs, frames, !a.title.empty() ? a.title : "CDKF-Track comparison: " + names_list, &o));
  return plots + o.svgs.size();
}

}  // namespace

// Checks the options, loads the runs (stored ones, then result folders), analyses each (tracks
// its inputs, evaluates with marks), writes the pages and says what it wrote.
int RunReport(const ReportArgs& a, std::ostream& out, std::ostream& err) {
  if (!CheckReportOptions(a, err)) return kExitUsage;
  const std::optional<ReportInputs> in = ReadReportInputs(a, err);
  if (!in) return kExitUsage;
  const bool compare = a.runs.size() + a.results.size() > 1;
  const fs::path out_dir(a.out);
  auto fail = [&](const Status& st) {
    err << kPrefix << st.message() << "\n";
    return kExitUsage;
  };
  std::vector<ReportRun> runs;
  std::unique_ptr<History> history;
  if (!a.runs.empty()) {
    int code = kExitOk;
    history = OpenHistory(a.service, err, "report", &code);
    if (!history) return code;
  }
  for (int64_t id : a.runs) {
    ReportRun run;
    run.folder = "runs/" + std::to_string(runs.size() + 1) + "-run-" + std::to_string(id);
    const fs::path dir = compare ? out_dir / run.folder : out_dir;
    if (int rc = LoadStoredRun(a, *in, *history, id, dir, &run, err); rc != kExitOk) return rc;
    runs.push_back(std::move(run));
  }
  for (const std::string& spec : a.results) {
    ReportRun run;
    if (Status st = LoadResultsRun(a, *in, spec, runs.size(), &run, err); !st.ok()) {
      return fail(st);
    }
    runs.push_back(std::move(run));
  }
  for (ReportRun& run : runs) {
    if (Status st = Analyse(a, in->protocol, &run, err); !st.ok()) return fail(st);
  }
  Result<std::vector<FrameRef>> frames = ParseFrames(a.frames, runs[0].seqs);
  if (!frames.ok()) return fail(frames.status());
  Result<size_t> plots = WritePages(a, runs, *frames);
  if (!plots.ok()) return fail(plots.status());
  out << "cdkf report: " << runs.size() << (runs.size() == 1 ? " run, " : " runs compared, ")
      << runs[0].seqs.size() << " sequences, " << *plots << " plots -> "
      << (out_dir / "index.html").string() << "\n";
  return kExitOk;
}

}  // namespace cdkf::client
