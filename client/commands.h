// The cdkf command-line commands. Each command is a plain arguments struct, a Register function
// that binds it to CLI11, and a Run function that returns the process exit code and writes to
// the given streams (so tests can run a command in-process).
#pragma once

#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cdkf/status.h"

namespace cdkf::client {

struct EvalArgs {
  std::string labels;
  std::string seqmap;
  std::string results;
  std::string protocol = "ab3dmot";
  double iou = 0.25;
  std::string object_class = "car";
  bool fixed = false;
  bool json = false;
  bool per_recall = false;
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

struct TrackArgs {
  std::vector<std::string> det;  // NAME=DIR, ego first
  std::string seqmap;
  std::string preset = "ab3dmot";
  std::string config;  // a JSON config file; overrides --preset
  std::string mode = "aggregate";
  std::string out;
  bool print_config = false;
};
void RegisterTrack(CLI::App& app, TrackArgs& args, int& exit_code);
int RunTrack(const TrackArgs& args, std::ostream& out, std::ostream& err);

struct StatsArgs {
  std::string dir;      // a data set in the V2V4Real layout
  std::string compare;  // optional second data set, printed side by side
  bool json = false;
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

// The service commands (cdkf-server over Cyclone DDS).
struct ServiceArgs {
  std::string dds_config;
  uint32_t domain = 0;
  std::string partition = "cdkf";
  int timeout_ms = 5000;
  bool json = false;
  // submit
  std::vector<std::string> det;
  std::string labels, seqmap, preset = "cdkf", config, name;
  int batch_frames = 64;
  int window = 4;
  int64_t resume_run = 0;  // submit --resume RUN
  // runs / summary / compare / tracks / export
  std::string preset_filter, status_filter, since;  // since: UTC date/time prefix, e.g. 2026-12-01
  int64_t run_id = 0, run_b = 0;
  bool per_sequence = false;
  std::string sequence;
  int frame = -1;
  std::string out_dir;
};
void RegisterService(CLI::App& app, ServiceArgs& args, int& exit_code);
int RunSubmit(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunRuns(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunSummary(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunStatus(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunCompare(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunTracks(const ServiceArgs& args, std::ostream& out, std::ostream& err);
int RunExport(const ServiceArgs& args, std::ostream& out, std::ostream& err);

}  // namespace cdkf::client
