// The cdkf command-line commands. Each command is a plain arguments struct, a Register function
// that binds it to CLI11, and a Run function that returns the process exit code and writes to
// the given streams (so tests can run a command in-process).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <iosfwd>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/protocol/messages.h"
#include "cdkf/status.h"

namespace cdkf::dataset {
struct SeqmapEntry;  // dataset/kitti_io.h
}  // namespace cdkf::dataset

namespace cdkf::client {

class Session;  // rpc.h

// The help text of --preset (track, submit): the presets by name, and which is the project's
// best full method (the default of both).
std::string PresetHelp();

struct EvalArgs {
  std::string labels;
  std::string seqmap;
  std::string results;
  std::string protocol = "ab3dmot";
  double iou = 0.25;
  // Object classes to evaluate (car, pedestrian, cyclist); empty: each of them that has a result
  // box (car when none has). With several: each class, and their mean (percentages averaged over
  // the classes, counts summed) at the top level of --json.
  std::vector<std::string> classes;
  bool fixed = false;
  bool json = false;
  bool csv = false;  // the metrics table as CSV
  bool per_recall = false;
  // Metric families, comma-separated: ab3dmot (sAMOTA ... FN), hota (HOTA, DetA, AssA, LocA, ...,
  // TrackEval's), identity (IDF1, IDR, IDP, TrackEval's at IoU 0.5).
  std::string metrics = "ab3dmot,hota,identity";
  // Threads that read the sequences and evaluate the metric families side by side (0: the
  // machine's cores); the results are the serial evaluation's, bit for bit.
  int jobs = 0;
};
void RegisterEval(CLI::App& app, EvalArgs& args, int& exit_code);
int RunEval(const EvalArgs& args, std::ostream& out, std::ostream& err);

// One --det NAME=DIR option.
struct AgentInput {
  std::string name;
  std::string dir;
};
// Parses --det options; InvalidArgument naming the option for a missing '=', a DIR that is not
// a directory, or a name given twice.
Result<std::vector<AgentInput>> ParseAgents(const std::vector<std::string>& specs);
// The agents as a run records them (protocol::AgentSource): each name, its folder as given and
// the absolute folder it resolves to here (symlinks followed), so that `cdkf show` says where
// the data came from.
std::vector<protocol::AgentSource> AgentSources(const std::vector<AgentInput>& agents);

struct TrackArgs {
  std::vector<std::string> det;  // NAME=DIR, ego first
  std::string seqmap;
  std::string preset = "cdkf";  // the same default as submit
  std::string config;           // a JSON config file; overrides --preset
  std::string mode = "aggregate";
  std::string out;
  // Also write each pipeline stage's boxes as result files: DIR/{projected,refined,
  // representatives,tracks}/SSSS.txt (aggregate mode only).
  std::string dump_stages;
  bool print_config = false;
  // Print the parameter reference of configuration files (configs/README.md) and exit.
  bool print_config_reference = false;
  int max_boxes = 1000;  // detections per frame, all agents: the server's --max-boxes default
  // NAME=FRAMES: that agent's boxes arrive that many frames late (dataset/agent_delay.h).
  std::vector<std::string> agent_delay;
  // NAME=MEAN_MS[:JITTER_MS]: a random latency per capture, drawn from latency_seed.
  std::vector<std::string> agent_latency;
  uint64_t latency_seed = 1;
  bool no_latency_compensation = false;  // the configuration's latency compensation off
};
void RegisterTrack(CLI::App& app, TrackArgs& args, int& exit_code);
int RunTrack(const TrackArgs& args, std::ostream& out, std::ostream& err);

struct StatsArgs {
  std::string dir;      // a data set in the V2V4Real layout, or "" with --labels and --seqmap
  std::string compare;  // optional second data set (V2V4Real layout), printed side by side
  bool json = false;
  // Instead of `dir`: the folders as cdkf track and cdkf eval take them (KITTI).
  std::vector<std::string> det;  // NAME=DIR, ego first (as cdkf track)
  std::string labels;            // label folder
  std::string seqmap;            // seqmap file
};
void RegisterStats(CLI::App& app, StatsArgs& args, int& exit_code);
int RunStats(const StatsArgs& args, std::ostream& out, std::ostream& err);

struct SimulateArgs {
  std::string out;
  int sequences = 2;
  int frames = 150;
  int agents = 2;
  uint64_t seed = 1;
  std::string profile = "v2v4real";
};
void RegisterSimulate(CLI::App& app, SimulateArgs& args, int& exit_code);
int RunSimulate(const SimulateArgs& args, std::ostream& out, std::ostream& err);

// The service commands (cdkf-server over Cyclone DDS, or a database file).
//
// The connection options every command that talks to a server takes (AddDdsOptions,
// AddServiceOptions, AddDbOption in service_util.h and history.h): where the server is, who this
// client is, and how to print.
struct ConnectionArgs {
  std::string dds_config;
  uint32_t domain = 0;
  std::string partition = "cdkf";
  // --identity (default $CDKF_IDENTITY): join the client partition "<partition>/<identity>" of a
  // server with --client-partitions (transport/security/README.md, "Identities").
  std::string identity;
  int timeout_ms = 5000;
  bool json = false;
  std::string credential_dir;  // --credentials (client/credentials.h)
  // History (history_commands.cpp): --db FILE reads a database file instead of a server.
  std::string db;
  // A session already joined with these options, which the command uses instead of joining DDS
  // itself (the Python module's cdkf.Client keeps one across its calls); nullptr: a new one.
  std::shared_ptr<Session> session;
};
// cdkf submit's inputs and run: what is tracked, how, and how it is sent.
struct SubmitOptions {
  std::vector<std::string> det;
  std::string labels, seqmap, preset = "cdkf", config;
  std::string name;  // submit: the run's name; runs: the name filter
  int batch_frames = 64;
  int window = 4;
  int64_t resume_run = 0;  // submit --resume RUN
  int failover_s = 60;     // submit --failover: seconds to look for a server to continue on
  // Late agents, as cdkf track takes them: NAME=FRAMES and NAME=MEAN_MS[:JITTER_MS], the seed.
  std::vector<std::string> agent_delay, agent_latency;
  uint64_t latency_seed = 1;
};
// The run a history command addresses and what it does with it (summary, show, tracks, export,
// abort, tag, delete).
struct RunOptions {
  int64_t run_id = 0, run_b = 0;
  bool per_sequence = false;
  std::string sequence;
  int frame = -1;
  std::string out_dir;
  std::string reason = "aborted by the client";  // abort
  std::vector<std::string> tags;                 // submit/tag: KEY=VALUE; runs: KEY or KEY=VALUE
  std::vector<std::string> remove_tags;          // tag --remove
  std::string note;                              // submit/tag --note
  bool note_given = false;                       // tag: --note was given (an empty one clears it)
  bool csv = false;                              // --csv: tables as CSV
};
// cdkf runs' filters, order and page, and cdkf compare's runs and statistics.
struct HistoryQueryOptions {
  std::string preset_filter, status_filter, since;  // since: UTC, as ParseIsoTime writes it
  std::string dataset_filter;                       // runs --dataset
  std::vector<std::string> where;                   // runs --where
  std::vector<std::string> columns;                 // runs --columns (empty: the default columns)
  std::string sort = "id";                          // runs --sort
  int64_t limit = 0, offset = 0;                    // runs --limit --offset
  std::vector<int64_t> run_ids;                     // compare RUN RUN...
  std::string group;                  // runs/compare --group: a sweep's id (tag sweep.id)
  std::string metric = "samota";      // compare --per-sequence --metric
  int bootstrap = 1000;               // compare --bootstrap: resamples of the sequences
  uint64_t bootstrap_seed = 1;        // compare --seed
  double confidence = 0.95;           // compare --confidence: coverage of the intervals
  bool allow_different_data = false;  // compare --allow-different-data
};
// The arguments of the service and history commands, one struct that CLI11 binds for all of
// them; a function that needs only the connection takes a ConnectionArgs.
struct ServiceArgs : ConnectionArgs, SubmitOptions, RunOptions, HistoryQueryOptions {};
void RegisterService(CLI::App& app, ServiceArgs& args, int& exit_code);
// runs, summary, show, compare, tracks, export, tag, delete (history_commands.cpp).
void RegisterHistory(CLI::App& app, ServiceArgs& args, int& exit_code);
int RunSubmit(const ServiceArgs& args, std::ostream& out, std::ostream& err);
// What cdkf submit streams, built by the caller instead of read from --det folders (the Python
// module's arrays): the agents as the run records them, ego first, and every frame in order
// (protocol::BuildWireFrames' layout). `args` gives the run (name, preset or config, tags, note,
// dataset: --seqmap, the name the run records), the batches and the connection; its --det and
// --labels are not read.
struct SubmitData {
  std::vector<protocol::AgentSource> agents;
  std::vector<transport::Frame> frames;
};
int RunSubmitData(const ServiceArgs& args, SubmitData data, std::ostream& out, std::ostream& err);
int RunRuns(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunSummary(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunStatus(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunCompare(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunTracks(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunExport(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunAbort(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunShow(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunTag(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunDelete(const ServiceArgs& args, std::ostream& out, std::ostream& err);
// Tags KEY=VALUE as a map; InvalidArgument naming a bad or repeated one.
Result<std::map<std::string, std::string>> ParseTagAssignments(
    const std::vector<std::string>& specs);

// cdkf gate: evaluate (like cdkf eval, or a run stored by cdkf-server) and check the metrics
// against requirements and a baseline, for CI. Exit 0 all checks pass, 1 a check failed, 2 usage
// or input error, 3/4 as the service commands (--run only).
struct GateArgs {
  // Offline: evaluate result files exactly like cdkf eval.
  std::string labels, seqmap, results;
  std::string protocol = "ab3dmot";
  double iou = 0.25;
  std::string object_class = "car";
  bool fixed = false;
  // Or the stored evaluation of a run (evaluation.overall.<protocol>); service options only.
  int64_t run_id = 0;
  ConnectionArgs service;            // --run: the connection options
  std::vector<std::string> require;  // "metric op number", e.g. "samota>=85"
  std::string require_file;          // one requirement per line, '#' comments
  std::string baseline;              // cdkf eval --json / cdkf gate --json / cdkf summary --json
  bool allow_mismatch = false;       // compare with a baseline of another protocol, IoU, data
  double max_drop = 0.5;             // [percentage points] for the percentage metrics
  std::string max_increase;          // "N" or "N%" for ids frag fp fn; "" = report only
  std::string junit, json;           // report files ("-": the JSON report on stdout)
  bool check_only = false;           // --check: validate the options and inputs, evaluate nothing
};
void RegisterGate(CLI::App& app, GateArgs& args, int& exit_code);
int RunGate(const GateArgs& args, std::ostream& out, std::ostream& err);

// One parsed --require expression.
struct Requirement {
  std::string text;    // as given
  std::string metric;  // a key of cdkf eval --json
  std::string op;      // >= <= > < ==
  double value = 0;
};
// InvalidArgument naming the expression and what is wrong with it.
Result<Requirement> ParseRequirement(const std::string& text);

// cdkf report: a self-contained HTML page with SVG plots of a run (from cdkf-server) or of
// result files (offline).
struct ReportArgs {
  // Stored runs (a cdkf-server, or the database of --db): one is a run's report, several (or
  // with --results) a comparison page.
  std::vector<int64_t> runs;
  ConnectionArgs service;            // DDS options, --db
  std::vector<std::string> results;  // offline result folders, [NAME=]DIR (repeatable)
  std::vector<std::string> det;      // NAME=DIR, ego first (boxes in the ego frame)
  std::string labels, seqmap;
  std::string preset;           // "" = the run's preset (server) or cdkf
  std::string config;           // a JSON tracker configuration; overrides --preset
  double iou = 0.25;            // offline evaluation (the server form uses the run's)
  std::string protocol = "3d";  // whose matching marks the boxes (TP, FP, misses, ID switches)
  std::string frames;           // "SEQ:F,SEQ:F"; "" = the middle frame of each sequence (at most 4)
  bool players = true;          // a sequence player page per sequence
  std::string out;
  std::string title;
};
void RegisterReport(CLI::App& app, ReportArgs& args, int& exit_code);
int RunReport(const ReportArgs& args, std::ostream& out, std::ostream& err);

// cdkf sweep: one run per configuration of a grid (sweep_command.cpp), and their evaluations.
struct SweepArgs {
  ServiceArgs service;  // --det, --labels, --seqmap, --name (a prefix), batches, DDS, --json
  std::string grid;     // --config-grid FILE
  int parallel = 2;     // runs submitted at once
  std::string protocol = "3d";
};
void RegisterSweep(CLI::App& app, SweepArgs& args, int& exit_code);
int RunSweep(const SweepArgs& args, std::ostream& out, std::ostream& err);

// cdkf fit-errors: the detection localization error model from a data set with ground truth.
struct FitErrorsArgs {
  std::string data;
  std::string train = "0000-0025";
  std::string validate = "0026-0031";
  double min_iou = 0.1;
  bool cooperative_range = false;  // V2V4Real has no agent poses: its ranges are from the ego
  std::string out;
  bool json = false;
};
void RegisterFitErrors(CLI::App& app, FitErrorsArgs& args, int& exit_code);
int RunFitErrors(const FitErrorsArgs& args, std::ostream& out, std::ostream& err);

// cdkf cv: k-fold cross-validation of configurations over whole sequences (cv_command.cpp).
struct CvArgs {
  std::string data;                  // a data set in the V2V4Real layout
  std::string sequences;             // FIRST-LAST, "" = every sequence of the seqmap
  std::vector<std::string> agents;   // folders under detection/, ego first; empty = all
  std::vector<std::string> presets;  // candidates
  std::vector<std::string> configs;
  std::string grid;
  int folds = 4;
  uint64_t seed = 1;
  std::string refit = "all";  // all | error-model | none
  int train_epochs = 150;     // cdkf-train's, as the shipped model was trained
  double iou = 0.25;
  std::string object_class = "car";
  int jobs = 2;
  std::string work_dir;
  bool per_fold = false;
  bool json = false;
};
void RegisterCv(CLI::App& app, CvArgs& args, int& exit_code);
int RunCv(const CvArgs& args, std::ostream& out, std::ostream& err);

// The seqmap's sequences whose names lie in "FIRST-LAST" (inclusive, compared as text);
// InvalidArgument naming `option` for a malformed range or one without a sequence.
Result<std::vector<std::string>> SequencesIn(const std::vector<dataset::SeqmapEntry>& seqmap,
                                             const std::string& range, const char* option);

// Adds the options of a fit on a data set (fit-errors, fit-confidence) to `cmd`: --data (a data
// set in the V2V4Real layout, required), --train and --validate (FIRST-LAST), --out (the model
// file to write) and --json (print the model and its calibration as JSON).
void AddFitOptions(CLI::App* cmd, std::string* data, std::string* train, std::string* validate,
                   std::string* out, bool* json);

// cdkf fit-confidence: the track confidence model (tracker/track_confidence.h) from the tracks
// of a configuration (its confidence switched off) on a data set with ground truth.
struct FitConfidenceArgs {
  std::string data;
  std::string train = "0000-0019";
  std::string validate = "0020-0025";
  std::string preset = "cdkf";
  std::string config;     // a JSON config file; overrides --preset
  double min_iou = 0.25;  // a track-frame is true when it matches a ground-truth box at this IoU
  double l2 = 1e-4;
  std::string out;
  bool json = false;
};
void RegisterFitConfidence(CLI::App& app, FitConfidenceArgs& args, int& exit_code);
int RunFitConfidence(const FitConfidenceArgs& args, std::ostream& out, std::ostream& err);

}  // namespace cdkf::client
