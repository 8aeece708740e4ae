// The runs cdkf report draws (report_command.cpp): what it knows of each run and how it loads
// it. A run is a stored run (cdkf-server or a database file, through History) or a result
// folder; its sequences carry the tracks, the ground truth, the evaluator's marks of every box
// (eval::EvaluateWithMarks), the input frames and the representatives the pipeline tracked.
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/status.h"
#include "cdkf/storage/run_input.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "commands.h"
#include "history.h"
#include "report_scene.h"

namespace cdkf::client::report {

inline constexpr const char* kPrefix = "cdkf report: ";
// The protocols' names in the order of eval::kReportedProtocols.
inline constexpr const char* kProtocols[] = {eval::ProtocolName(eval::kReportedProtocols[0]),
                                             eval::ProtocolName(eval::kReportedProtocols[1])};

struct Sequence {
  dataset::SeqmapEntry entry;
  std::vector<eval::TrackingObject> ground_truth;  // empty without labels
  std::vector<eval::TrackingObject> results;
  // The evaluator's marks (empty without labels): per result and per ground-truth box.
  std::vector<eval::BoxMark> result_marks, gt_marks;
  std::vector<int> result_match, gt_match;
  std::vector<char> id_switch;
  // The input frames (per frame of the entry, per agent; empty without detections) and the
  // pipeline's representatives at each of them.
  std::vector<std::vector<tracker::AgentFrame>> inputs;
  std::vector<std::vector<tracker::Detection>> representatives;
};

struct ReportRun {
  std::string name;              // in a comparison
  std::string folder;            // its own report's folder (relative to the comparison's)
  int64_t run_id = 0;            // stored run, 0 for a result folder
  nlohmann::json run = nullptr;  // the stored run record
  std::string results_dir;
  std::string inputs_note;  // where the ground truth and the detections came from
  std::vector<std::string> agents;
  bool have_labels = false, have_seqmap = false;
  tracker::CdkfParams params;
  std::string params_note;
  nlohmann::json evaluation = nullptr, sweeps = nlohmann::json::object(),
                 alphas = nlohmann::json::object();
  bool can_sweep = false;  // ground truth to re-evaluate the tracks against
  std::vector<Sequence> seqs;
};

struct FrameRef {
  std::string sequence;
  int frame = 0;
};

std::string Fixed(double v, int decimals);
Status WriteFile(const std::filesystem::path& path, const std::string& text);

// The classes of an evaluation document: those under "classes" in the order of "class", or the
// one "class" names (car for a document from before classes).
std::vector<std::string> ClassesOfDocument(const nlohmann::json& e);
// --frames (SEQ:FRAME,...) over `seqs`; "" = the middle frame of each of the first four.
Result<std::vector<FrameRef>> ParseFrames(const std::string& spec,
                                          const std::vector<Sequence>& seqs);
// What a run's view of a frame shows (its boxes marked, its agents' detections in the ego
// frame, its representatives).
FrameScene SceneAt(const ReportRun& run, const Sequence& s, int frame);
const Sequence* FindSequence(const ReportRun& run, const std::string& name);

// Loading, in the order RunReport calls it.
// Splits "NAME=DIR" (or a bare DIR, named by its last component).
std::pair<std::string, std::string> NamedFolder(const std::string& spec);
// The stored run `id`: its record and evaluation, its tracks written under `dir` as result
// files (their sequences in *names). An exit code, after printing why.
int FetchRun(History& history, int64_t id, const std::string& dir, ReportRun* run,
             std::vector<std::string>* names, std::ostream& err);
// The sequences and result files of a run from run->results_dir: the seqmap's, else `names`
// with the frame range their tracks cover.
Status ReadResults(const std::vector<dataset::SeqmapEntry>& seqmap,
                   const std::vector<std::string>& names, ReportRun* run);
// --labels and --det (the options' inputs) for every sequence of `run`.
Status ReadOptionInputs(const ReportArgs& a, const std::vector<AgentInput>& agents, ReportRun* run);
// A stored run's input frames, as the server stored them, for every sequence of `run`: the
// ground truth (where a frame had it) and every agent's detections with its pose.
Status UseStoredInputs(std::vector<storage::FrameInput> frames, ReportRun* run);
// The configuration that draws the representatives: --config, --preset, a result folder's
// config.json or a stored run's configuration, else its preset or cdkf.
Status ChooseParams(const ReportArgs& a, ReportRun* run, std::ostream& err);
// Evaluation (a result folder's; a stored run's sweep), the marks of `protocol` and the
// representatives of a loaded run.
Status Analyse(const ReportArgs& a, eval::Protocol protocol, ReportRun* run, std::ostream& err);

}  // namespace cdkf::client::report
