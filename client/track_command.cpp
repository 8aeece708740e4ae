// cdkf track: offline tracking of AB3DMOT detection files with a named preset.
#include <array>
#include <filesystem>
#include <future>
#include <iostream>
#include <map>
#include <string>

#include "cdkf/dataset/agent_delay.h"
#include "cdkf/dataset/config.h"
#include "cdkf/dataset/config_params.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/tracker/cdkf_pipeline.h"
#include "cdkf/transport/dds.h"
#include "commands.h"
#include "offline.h"
#include "progress.h"

namespace cdkf::client {

std::vector<protocol::AgentSource> AgentSources(const std::vector<AgentInput>& agents) {
  std::vector<protocol::AgentSource> out;
  for (const AgentInput& a : agents) {
    std::error_code ec;
    std::filesystem::path absolute = std::filesystem::weakly_canonical(a.dir, ec);
    if (ec) absolute = std::filesystem::absolute(a.dir, ec);
    out.push_back({a.name, a.dir, ec ? a.dir : absolute.string()});
  }
  return out;
}

Result<std::vector<AgentInput>> ParseAgents(const std::vector<std::string>& specs) {
  std::vector<AgentInput> agents;
  std::map<std::string, bool> seen;
  for (const std::string& spec : specs) {
    const size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size()) {
      return Status::InvalidArgument("--det '" + spec + "': expected NAME=DIR, e.g. ego=det/ego");
    }
    AgentInput a{spec.substr(0, eq), spec.substr(eq + 1)};
    // A name becomes a folder under --out (--mode single) and a wire string: a sequence name's
    // rules.
    CDKF_RETURN_IF_ERROR(transport::CheckPlainName(a.name, "--det", "an agent name"));
    if (!std::filesystem::is_directory(a.dir)) {
      return Status::InvalidArgument("--det " + a.name + ": '" + a.dir + "' is not a directory");
    }
    if (seen[a.name]) return Status::InvalidArgument("--det: agent '" + a.name + "' given twice");
    seen[a.name] = true;
    agents.push_back(a);
  }
  return agents;
}

namespace {

// The pipeline stages --dump-stages writes, each to DIR/<kStageNames[stage]>/SSSS.txt.
enum Stage { kProjected, kRefined, kRepresentatives, kTracks, kNumStages };
constexpr std::array<const char*, kNumStages> kStageNames = {"projected", "refined",
                                                             "representatives", "tracks"};
using StageTexts = std::array<std::string, kNumStages>;

// Appends one stage's boxes of a frame as result lines. Detections have no track ids: each box
// takes the next id of *next_id, so that the evaluator takes every box for a track of its own;
// the score column is the detection's score.
void AppendStageLines(int frame, const std::vector<tracker::Detection>& boxes, int* next_id,
                      std::string* text) {
  for (const tracker::Detection& d : boxes) {
    tracker::TrackOutput t;
    t.id = (*next_id)++;
    t.box = d.box;
    t.info = d;
    dataset::AppendResultLine(frame, t, text);
  }
}

// Appends frame f's stages before tracking (projected, refined, representatives) to `stages`,
// ids counting from 1 in each sequence per stage: the observer of tracker::TrackSequence.
tracker::StepObserver StageWriter(int first_frame, StageTexts* stages) {
  std::array<int, kNumStages> stage_id;
  stage_id.fill(1);
  return
      [first_frame, stages, stage_id](size_t f, const tracker::PerClassPipeline& pipeline) mutable {
        const int frame = first_frame + static_cast<int>(f);
        AppendStageLines(frame, pipeline.last_projected(), &stage_id[kProjected],
                         &(*stages)[kProjected]);
        AppendStageLines(frame, pipeline.last_refined(), &stage_id[kRefined], &(*stages)[kRefined]);
        AppendStageLines(frame, pipeline.last_measurements(), &stage_id[kRepresentatives],
                         &(*stages)[kRepresentatives]);
      };
}

Status CreateFolder(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::IoError(dir.string() + ": cannot create: " + ec.message());
  return Status::Ok();
}

// Tracks one group of agents (aggregated per frame) over all sequences and writes the results;
// with a `stages_dir`, also every stage's boxes (--dump-stages), the tracks being the results.
// A sequence without a single detection in any agent's folder is tracked (it gives an empty
// result file) with a warning on `err`: a wrong --det folder or seqmap looks like that.
Status TrackGroup(const std::vector<AgentInput>& agents,
                  const std::vector<dataset::SeqmapEntry>& seqmap,
                  const tracker::CdkfParams& params, const OfflineDelays& delays,
                  const std::filesystem::path& out_dir, const std::filesystem::path& stages_dir,
                  int max_boxes, Progress& progress, int64_t* lines_written, std::ostream& err) {
  CDKF_RETURN_IF_ERROR(CreateFolder(out_dir));
  if (!stages_dir.empty()) {
    for (const char* stage : kStageNames) CDKF_RETURN_IF_ERROR(CreateFolder(stages_dir / stage));
  }
  std::vector<std::string> dirs;
  for (const AgentInput& a : agents) dirs.push_back(a.dir);
  // Reading and writing overlap the tracking: sequence q + 1's files are read, and sequence
  // q - 1's results formatted and written, on two other threads while sequence q is tracked.
  // Errors come in the serial order: a failed write of q - 1 before anything of q.
  auto read = [&](size_t q) {
    return std::async(std::launch::async,
                      [&dirs, e = seqmap[q]] { return dataset::ReadAgentFrames(dirs, e); });
  };
  auto write = [&](const dataset::SeqmapEntry& e,
                   std::vector<std::vector<tracker::TrackOutput>> outputs, StageTexts stages) {
    return std::async(
        std::launch::async,
        [&out_dir, &stages_dir, e, outputs = std::move(outputs),
         stages = std::move(stages)]() mutable -> Status {
          std::string text;
          for (size_t f = 0; f < outputs.size(); ++f) {
            for (const tracker::TrackOutput& t : outputs[f])
              dataset::AppendResultLine(e.first + static_cast<int>(f), t, &text);
          }
          const std::string file = e.name + ".txt";
          CDKF_RETURN_IF_ERROR(dataset::WriteTextFile((out_dir / file).string(), text));
          if (!stages_dir.empty()) {
            stages[kTracks] = std::move(text);
            for (int s = 0; s < kNumStages; ++s) {
              CDKF_RETURN_IF_ERROR(
                  dataset::WriteTextFile((stages_dir / kStageNames[s] / file).string(), stages[s]));
            }
          }
          return Status::Ok();
        });
  };
  int next_id = 1;  // AB3DMOT's ID counter carries across sequences
  std::future<Result<tracker::AgentFrames>> next_frames;
  if (!seqmap.empty()) next_frames = read(0);
  std::future<Status> written = std::async(std::launch::deferred, [] { return Status::Ok(); });
  for (size_t q = 0; q < seqmap.size(); ++q) {
    const dataset::SeqmapEntry& e = seqmap[q];
    Result<tracker::AgentFrames> frames = next_frames.get();
    if (!frames.ok()) {
      CDKF_RETURN_IF_ERROR(written.get());
      return frames.status();
    }
    if (q + 1 < seqmap.size()) next_frames = read(q + 1);
    StageTexts stages;
    Result<std::vector<std::vector<tracker::TrackOutput>>> outputs =
        TrackOfflineSequence(params, std::move(*frames), delays, e, max_boxes, &next_id, err,
                             stages_dir.empty() ? nullptr : StageWriter(e.first, &stages));
    CDKF_RETURN_IF_ERROR(written.get());  // sequence q - 1's file, written meanwhile
    if (!outputs.ok()) return outputs.status();
    for (const auto& frame : *outputs) *lines_written += static_cast<int64_t>(frame.size());
    progress.Advance(e.num_frames());
    written = write(e, std::move(*outputs), std::move(stages));
  }
  CDKF_RETURN_IF_ERROR(written.get());
  return Status::Ok();
}

}  // namespace

Result<std::vector<std::vector<tracker::TrackOutput>>> TrackOfflineSequence(
    const tracker::CdkfParams& params, tracker::AgentFrames frames, const OfflineDelays& delays,
    const dataset::SeqmapEntry& e, int max_boxes, int* next_id, std::ostream& warnings,
    const tracker::StepObserver& observe) {
  tracker::AgentAges ages;
  if (!delays.delays.empty()) {
    dataset::ApplyAgentDelays(delays.delays, delays.agents, params.latency.frame_period,
                              delays.seed, e.name, &frames, &ages);
  }
  // The server's per-frame limit, so that a frame is refused alike offline and online.
  size_t total = 0;
  for (int f = 0; f < e.num_frames(); ++f) {
    size_t boxes = 0;
    for (const auto& agent : frames) boxes += agent[f].size();
    total += boxes;
    if (static_cast<int64_t>(boxes) > max_boxes) {
      return Status::InvalidArgument("sequence " + e.name + " frame " +
                                     std::to_string(e.first + f) + ": " + std::to_string(boxes) +
                                     " detections, the limit is " + std::to_string(max_boxes) +
                                     " (--max-boxes)");
    }
  }
  if (total == 0) {
    warnings << "cdkf track: warning: sequence " << e.name << " has no detections in any --det "
             << "folder (is the folder or the seqmap right?)\n";
  }
  return tracker::TrackSequence(params, frames, ages, next_id, observe);
}

std::string PresetHelp() {
  std::string names;
  for (const std::string& n : dataset::PresetNames()) names += (names.empty() ? "" : ", ") + n;
  return "Tracker preset: " + names +
         " (cdkf: the project's best full method; cdkf-paper: the paper as written; ab3dmot: "
         "the baseline)";
}

void RegisterTrack(CLI::App& app, TrackArgs& args, int& exit_code) {
  CLI::App* cmd = app.add_subcommand("track", "Track AB3DMOT detection files offline");
  cmd->add_option("--det", args.det,
                  "Agent detections NAME=DIR (repeatable; ego first). DIR holds SSSS.txt files");
  cmd->add_option("--seqmap", args.seqmap, "Seqmap file: 'SSSS empty FIRST LAST' per line")
      ->check(CLI::ExistingFile);
  cmd->add_option("--preset", args.preset, PresetHelp())
      ->check(CLI::IsMember(dataset::PresetNames()));
  cmd->add_option("--config", args.config, "JSON tracker configuration (overrides --preset)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--print-config", args.print_config, "Print the active configuration as JSON");
  cmd->add_flag("--print-config-reference", args.print_config_reference,
                "Print the reference of every configuration key (configs/README.md) as Markdown");
  cmd->add_option("--mode", args.mode,
                  "aggregate: all agents' boxes of a frame in one list; single: each agent alone")
      ->check(CLI::IsMember({"aggregate", "single"}));
  cmd->add_option("--out", args.out, "Output folder for result files SSSS.txt");
  cmd->add_option("--max-boxes", args.max_boxes,
                  "Detections per frame, all agents together (as cdkf-server's --max-boxes)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--agent-delay", args.agent_delay,
                  "NAME=FRAMES: that agent's boxes arrive FRAMES frames late, as over a real V2V "
                  "link (frame t gets its boxes of frame t - FRAMES; repeatable; not the ego)");
  cmd->add_option("--agent-latency", args.agent_latency,
                  "NAME=MEAN_MS[:JITTER_MS]: that agent's every capture arrives after a random "
                  "latency, max(0, normal(MEAN, JITTER)) ms; each frame gets its newest arrived "
                  "capture (repeatable; not the ego)");
  cmd->add_option("--latency-seed", args.latency_seed,
                  "Seed of the --agent-latency draws (each sequence and agent draws its own)");
  cmd->add_flag("--no-latency-compensation", args.no_latency_compensation,
                "Fuse late agents' boxes as they arrive, without bringing them to the frame's "
                "time (the configuration's latency_compensation.enabled off)");
  cmd->add_option("--dump-stages", args.dump_stages,
                  "Also write each stage's boxes as result files (aggregate mode): "
                  "DIR/{projected,refined,representatives,tracks}/SSSS.txt");
  cmd->callback([&args, &exit_code]() { exit_code = RunTrack(args, std::cout, std::cerr); });
}

int RunTrack(const TrackArgs& args, std::ostream& out, std::ostream& err) {
  if (args.print_config_reference) {
    out << dataset::ConfigReference();
    return 0;
  }
  Result<tracker::CdkfParams> params = args.config.empty() ? dataset::PresetByName(args.preset)
                                                           : dataset::LoadConfigFile(args.config);
  if (!params.ok()) {
    err << "cdkf track: " << params.status().message() << "\n";
    return 2;
  }
  if (args.no_latency_compensation) params->latency.compensation = false;
  if (args.print_config) {
    out << dataset::ConfigToJson(*params);
    if (args.det.empty()) return 0;  // only the configuration was asked for
  }
  if (args.det.empty() || args.seqmap.empty() || args.out.empty()) {
    err << "cdkf track: --det, --seqmap and --out are required\n";
    return 2;
  }
  if (!args.dump_stages.empty() && args.mode != "aggregate") {
    err << "cdkf track: --dump-stages needs --mode aggregate (the stages are those of one "
           "pipeline over all agents' boxes)\n";
    return 2;
  }
  auto agents = ParseAgents(args.det);
  if (!agents.ok()) {
    err << "cdkf track: " << agents.status().message() << "\n";
    return 2;
  }
  auto seqmap = dataset::ReadSeqmap(args.seqmap);
  if (!seqmap.ok()) {
    err << "cdkf track: " << seqmap.status().message() << "\n";
    return 2;
  }
  std::vector<std::string> names;
  for (const AgentInput& a : *agents) names.push_back(a.name);
  Result<std::vector<dataset::AgentDelay>> delays =
      dataset::ParseAgentLinks(args.agent_delay, args.agent_latency, names);
  if (!delays.ok()) {
    err << "cdkf track: " << delays.status().message() << "\n";
    return 2;
  }

  // Single mode tracks each agent alone; with several agents each gets OUT/<name>/.
  std::vector<std::pair<std::vector<AgentInput>, std::filesystem::path>> groups;
  if (args.mode == "aggregate" || agents->size() == 1) {
    groups.push_back({*agents, args.out});
  } else {
    for (const AgentInput& a : *agents)
      groups.push_back({{a}, std::filesystem::path(args.out) / a.name});
  }
  int64_t total_frames = 0;
  for (const auto& e : *seqmap) total_frames += e.num_frames();
  Progress progress("cdkf track", total_frames * static_cast<int64_t>(groups.size()), "frames");
  int64_t lines = 0;
  for (const auto& [group, dir] : groups) {
    OfflineDelays late{*delays, {}, args.latency_seed};
    for (const AgentInput& a : group) late.agents.push_back(a.name);
    Status st = TrackGroup(group, *seqmap, *params, late, dir, args.dump_stages, args.max_boxes,
                           progress, &lines, err);
    if (!st.ok()) {
      progress.Finish();
      err << "cdkf track: " << st.message() << "\n";
      return 2;
    }
  }
  progress.Finish();
  out << "cdkf track: " << (args.config.empty() ? "preset " + args.preset : "config " + args.config)
      << ", mode " << args.mode << ", " << seqmap->size() << " sequences, "
      << total_frames * static_cast<int64_t>(groups.size()) << " frames, " << lines
      << " result lines, " << static_cast<int64_t>(progress.Rate()) << " frames/s -> " << args.out
      << (args.dump_stages.empty() ? "" : " (stages -> " + args.dump_stages + ")") << "\n";
  return 0;
}

}  // namespace cdkf::client
