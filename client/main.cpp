// cdkf: the CDKF-Track command-line client.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include "cdkf/version.h"
#include "commands.h"
#include "rpc.h"
#include "suggest.h"

int main(int argc, char** argv) {
  CLI::App app{"cdkf: cooperative 3D multi-object tracking (CDKF-Track) command-line client"};
  app.set_version_flag("--version", std::string("cdkf ") + cdkf::kBuild);
  app.require_subcommand(1);
  app.option_defaults()->always_capture_default();  // --help shows every option's default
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
  cdkf::client::CvArgs cv_args;
  cdkf::client::RegisterCv(app, cv_args, exit_code);
  cdkf::client::FitErrorsArgs fit_errors_args;
  cdkf::client::RegisterFitErrors(app, fit_errors_args, exit_code);
  cdkf::client::FitConfidenceArgs fit_confidence_args;
  cdkf::client::RegisterFitConfidence(app, fit_confidence_args, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error exits 2 (kExitUsage), whatever CLI11's own
    // code for it, with CLI11's message.
    if (app.exit(e) == 0) return 0;
    if (argc > 1 && argv[1][0] != '-') {
      std::vector<std::string> names;
      for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
        names.push_back(sub->get_name());
      if (std::find(names.begin(), names.end(), argv[1]) == names.end()) {
        const std::string near = cdkf::client::Nearest(argv[1], names);
        std::cerr << "cdkf: '" << argv[1] << "' is not a command"
                  << (near.empty() ? "" : "; did you mean '" + near + "'?")
                  << " (cdkf --help lists them)\n";
      }
    }
    return cdkf::client::kExitUsage;
  }
  return exit_code;
}
