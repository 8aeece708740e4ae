// cdkf simulate: writes synthetic cooperative driving scenes in the V2V4Real layout.
#include <iostream>
#include <string>

#include "cdkf/dataset/scene_sim.h"
#include "cdkf/dataset/scene_writer.h"
#include "commands.h"
#include "progress.h"

namespace cdkf::client {

void RegisterSimulate(CLI::App& app, SimulateArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand(
      "simulate", "Generate seeded synthetic multi-agent scenes in the V2V4Real file layout");
  cmd->add_option("--out", args.out, "Output folder (created)")->required();
  cmd->add_option("--sequences", args.sequences, "Number of sequences")->check(CLI::Range(1, 1000));
  cmd->add_option("--frames", args.frames, "Frames per sequence (10 Hz)")
      ->check(CLI::Range(1, 100000));
  cmd->add_option("--agents", args.agents, "Connected vehicles, the first is the ego")
      ->check(CLI::Range(1, 16));
  cmd->add_option("--seed", args.seed, "Random seed; the same seed gives identical files");
  cmd->add_option("--profile", args.profile, "v2v4real (default), easy or hard")
      ->check(CLI::IsMember(dataset::ProfileNames()));
  cmd->callback([&args, &exit_code]() { exit_code = RunSimulate(args, std::cout, std::cerr); });
}

int RunSimulate(const SimulateArgs& args, std::ostream& out, std::ostream& err) {
  Result<dataset::SimProfile> profile = dataset::ProfileByName(args.profile);
  if (!profile.ok()) {
    err << "cdkf simulate: " << profile.status().message() << "\n";
    return 2;
  }
  dataset::SimOptions options;
  options.sequences = args.sequences;
  options.frames = args.frames;
  options.agents = args.agents;
  options.seed = args.seed;
  options.profile_name = args.profile;
  options.profile = *profile;
  if (Status st = dataset::ValidateSimOptions(options); !st.ok()) {
    err << "cdkf simulate: " << st.message() << "\n";
    return 2;
  }
  Progress progress("cdkf simulate", args.sequences, "sequences");
  std::vector<dataset::SimSequence> sequences;
  size_t labels = 0, detections = 0;
  int reverts = 0;
  for (int s = 0; s < args.sequences; ++s) {
    Result<dataset::SimSequence> seq = dataset::SimulateSequence(options, s);
    Status st = seq.ok() ? dataset::WriteSimSequence(args.out, options, *seq) : seq.status();
    if (!st.ok()) {
      progress.Finish();
      err << "cdkf simulate: " << st.message() << "\n";
      return 2;
    }
    for (const auto& f : seq->frames) {
      labels += f.labels.size();
      for (const auto& d : f.detections_ego) detections += d.size();
    }
    reverts += seq->reverts;
    seq->frames.clear();  // keep only the per-sequence facts for scene.json
    sequences.push_back(std::move(*seq));
    progress.Advance();
  }
  if (Status st = dataset::WriteSimIndex(args.out, options, sequences); !st.ok()) {
    progress.Finish();
    err << "cdkf simulate: " << st.message() << "\n";
    return 2;
  }
  progress.Finish();
  out << "cdkf simulate: profile " << args.profile << ", seed " << args.seed << ", "
      << args.sequences << " sequences x " << args.frames << " frames, " << args.agents
      << " agents: " << labels << " ground-truth boxes, " << detections << " detections";
  if (reverts > 0) out << ", " << reverts << " overlap reverts";
  out << " -> " << args.out << "\n";
  return 0;
}

}  // namespace cdkf::client
