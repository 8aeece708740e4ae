// cdkf: the CDKF-Track command-line client.
#include <iostream>

#include <CLI/CLI.hpp>

#include "cdkf/version.h"
#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"cdkf: cooperative 3D multi-object tracking (CDKF-Track) command-line client"};
  app.set_version_flag("--version", std::string("cdkf ") + cdkf::kVersion);
  app.require_subcommand(1);
  app.fallthrough();
  int exit_code = 0;
  cdkf::client::EvalArgs eval_args;
  cdkf::client::TrackArgs track_args;
  cdkf::client::RegisterEval(app, eval_args, exit_code);
  cdkf::client::RegisterTrack(app, track_args, exit_code);
  cdkf::client::StatsArgs stats_args;
  cdkf::client::RegisterStats(app, stats_args, exit_code);
  cdkf::client::SimulateArgs simulate_args;
  cdkf::client::RegisterSimulate(app, simulate_args, exit_code);
  cdkf::client::ServiceArgs service_args;
  cdkf::client::RegisterService(app, service_args, exit_code);
  cdkf::client::GateArgs gate_args;
  cdkf::client::RegisterGate(app, gate_args, exit_code);
  cdkf::client::ReportArgs report_args;
  cdkf::client::RegisterReport(app, report_args, exit_code);
  cdkf::client::SweepArgs sweep_args;
  cdkf::client::RegisterSweep(app, sweep_args, exit_code);
  cdkf::client::FitErrorsArgs fit_errors_args;
  cdkf::client::RegisterFitErrors(app, fit_errors_args, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
