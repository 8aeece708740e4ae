// The AB3DMOT baseline tracker and the evaluator on the whole V2V4Real training split
// (32 sequences, 7,105 frames) when CDKF_DATA points at shared/data; on the bundled two-agent
// sample otherwise (the benchmark names say which). Reported as frames per second.
//
//   CDKF_DATA=../shared/data build/bin/cdkf_bench --benchmark_filter=V2V
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "cdkf/dataset/agent_delay.h"
#include "cdkf/dataset/config.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/eval/tracking_eval.h"
#include "cdkf/tracker/ab3dmot.h"

namespace cdkf {
namespace {

namespace fs = std::filesystem;

struct Split {
  std::string name;  // "V2V4Real-train" or "sample"
  std::vector<dataset::SeqmapEntry> seqmap;
  std::vector<tracker::AgentFrames> dets;      // per sequence: agents ego, 1
  std::vector<tracker::AgentFrames> ego_only;  // per sequence: agent ego
  std::vector<std::vector<eval::TrackingObject>> labels;
  int64_t frames = 0;
};

std::string Root() {
  const char* data = std::getenv("CDKF_DATA");
  if (data && fs::is_directory(fs::path(data) / "v2v4real" / "train")) {
    return (fs::path(data) / "v2v4real" / "train").string();
  }
  return CDKF_SAMPLE_DIR;
}

const Split& LoadSplit() {
  static const Split split = [] {
    Split s;
    const std::string root = Root();
    s.name = root == CDKF_SAMPLE_DIR ? "sample" : "V2V4Real-train";
    auto seqmap = dataset::ReadSeqmap(root + "/seqmap.txt");
    if (!seqmap.ok()) {
      std::cerr << seqmap.status().ToString() << "\n";
      std::exit(1);
    }
    s.seqmap = *seqmap;
    for (const auto& e : s.seqmap) {
      s.frames += e.num_frames();
      auto agents = dataset::ReadAgentFrames({root + "/detection/ego", root + "/detection/1"}, e);
      if (!agents.ok()) {
        std::cerr << agents.status().ToString() << "\n";
        std::exit(1);
      }
      s.ego_only.push_back({(*agents)[0]});
      s.dets.push_back(*agents);
      auto gt = dataset::ReadTrackingFile(root + "/label/" + e.name + ".txt",
                                          dataset::TrackingFileKind::kLabels);
      if (!gt.ok()) {
        std::cerr << gt.status().ToString() << "\n";
        std::exit(1);
      }
      s.labels.push_back(*gt);
    }
    return s;
  }();
  return split;
}

// Tracks every sequence; returns the result objects per sequence (for the evaluator benchmark).
// Tracks every sequence (ids carried across sequences); outputs per sequence, per frame.
std::vector<std::vector<std::vector<tracker::TrackOutput>>> TrackAll(const Split& s,
                                                                     int num_agents) {
  std::vector<std::vector<std::vector<tracker::TrackOutput>>> out;
  int next_id = 1;
  for (size_t q = 0; q < s.seqmap.size(); ++q) {
    const tracker::AgentFrames& agents = num_agents == 2 ? s.dets[q] : s.ego_only[q];
    out.push_back(tracker::TrackAggregated(tracker::Ab3dmotPreset(), agents, &next_id));
  }
  return out;
}

// The outputs as the evaluator reads them from result files.
std::vector<std::vector<eval::TrackingObject>> ToResults(
    const Split& s, const std::vector<std::vector<std::vector<tracker::TrackOutput>>>& outputs) {
  std::vector<std::vector<eval::TrackingObject>> out;
  for (size_t q = 0; q < outputs.size(); ++q) {
    std::vector<eval::TrackingObject> res;
    for (size_t f = 0; f < outputs[q].size(); ++f)
      for (const auto& t : outputs[q][f])
        res.push_back(dataset::ToResultObject(s.seqmap[q].first + static_cast<int>(f), t));
    out.push_back(std::move(res));
  }
  return out;
}

void BM_Ab3dmotTracker(benchmark::State& state) {
  const Split& s = LoadSplit();
  const int agents = static_cast<int>(state.range(0));
  state.SetLabel(s.name + (agents == 2 ? ", ego+1 aggregated" : ", ego only"));
  for (auto _ : state) benchmark::DoNotOptimize(TrackAll(s, agents));
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(s.frames) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Ab3dmotTracker)->Arg(2)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Evaluate(benchmark::State& state) {
  const Split& s = LoadSplit();
  const auto results = ToResults(s, TrackAll(s, 2));
  std::vector<eval::SequenceData> seqs;
  for (size_t q = 0; q < s.seqmap.size(); ++q) {
    seqs.push_back({s.seqmap[q].name, s.seqmap[q].num_frames(), s.labels[q], results[q]});
  }
  eval::EvalOptions opt;
  opt.protocol = state.range(0) == 0 ? eval::Protocol::kAb3dmot : eval::Protocol::k3d;
  state.SetLabel(s.name + ", aggregated AB3DMOT results, protocol " +
                 (state.range(0) == 0 ? "ab3dmot" : "3d") + " (42 passes)");
  for (auto _ : state) {
    auto r = eval::EvaluateTracking(seqs, opt);
    if (!r.ok()) state.SkipWithError(r.status().ToString().c_str());
    benchmark::DoNotOptimize(r);
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(s.frames) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Evaluate)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// One preset of the CDKF pipeline over the whole split (ego + 1), beside ab3dmot in the same run.
void BM_Pipeline(benchmark::State& state) {
  const Split& s = LoadSplit();
  static const char* kPresets[] = {"ab3dmot",    "tracker-only", "dbscan",  "graph-dbscan",
                                   "cdkf-paper", "cdkf",         "cascade", "tracker-only-learned"};
  constexpr int kNamedPresets = 7;  // the last entry is a configuration file in configs/
  const std::string name = kPresets[state.range(0)];
  const std::string configs = std::string(CDKF_SAMPLE_DIR) + "/../../configs/";
  const tracker::CdkfParams params = state.range(0) < kNamedPresets
                                         ? *dataset::PresetByName(name)
                                         : *dataset::LoadConfigFile(configs + name + ".json");
  state.SetLabel(s.name + ", preset " + name);
  for (auto _ : state) {
    int next_id = 1;
    for (const auto& agents : s.dets)
      benchmark::DoNotOptimize(tracker::TrackSequence(params, agents, &next_id));
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(s.frames) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Pipeline)->DenseRange(0, 7)->Unit(benchmark::kMillisecond);

// The cdkf preset with agent 1 two frames late (issue 35): arg 0 in time (the baseline, as
// BM_Pipeline/5), 1 late and compensated, 2 late without compensation; the frames are delayed
// once, outside the timing.
void BM_LateAgent(benchmark::State& state) {
  const Split& s = LoadSplit();
  tracker::CdkfParams params = *dataset::PresetByName("cdkf");
  const int mode = static_cast<int>(state.range(0));
  if (mode == 2) params.latency.compensation = false;
  std::vector<tracker::AgentFrames> frames = s.dets;
  std::vector<tracker::AgentAges> ages(frames.size());
  if (mode > 0) {
    const std::vector<std::string> names = {"ego", "1"};
    for (size_t q = 0; q < frames.size(); ++q) {
      dataset::ApplyAgentDelays({{"1", 2}}, names, params.latency.frame_period, 1, s.seqmap[q].name,
                                &frames[q], &ages[q]);
    }
  }
  static const char* kModes[] = {"in time", "200 ms late, compensated",
                                 "200 ms late, not compensated"};
  state.SetLabel(s.name + ", preset cdkf, agent 1 " + kModes[mode]);
  for (auto _ : state) {
    int next_id = 1;
    for (size_t q = 0; q < frames.size(); ++q)
      benchmark::DoNotOptimize(tracker::TrackSequence(params, frames[q], ages[q], &next_id));
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(s.frames) * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_LateAgent)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

// `cdkf track` as a user runs it (issue 36): the whole process on the split's files (start,
// reading, tracking, writing the result files) beside the in-process pipeline of the same preset
// on the same frames (BM_Pipeline's loop), both timed in each iteration; `x_in_process` is the
// process's wall time over the pipeline's, `cpu_x_in_process` its CPU time (user + system, from
// getrusage of the children) over the pipeline's, which a busy machine disturbs less. The
// iteration time is the process's wall time (manual time).
void BM_TrackProcess(benchmark::State& state) {
  const Split& s = LoadSplit();
  static const char* kPresets[] = {"cdkf", "ab3dmot"};
  const std::string preset = kPresets[state.range(0)];
  const tracker::CdkfParams params = *dataset::PresetByName(preset);
  const std::string root = Root();
  char dir[] = "/tmp/cdkf_bench_XXXXXX";
  if (::mkdtemp(dir) == nullptr) {
    state.SkipWithError("cannot create a temporary directory");
    return;
  }
  const std::string command = std::string(CDKF_CLI) + " track --det ego=" + root +
                              "/detection/ego --det 1=" + root + "/detection/1 --seqmap " + root +
                              "/seqmap.txt --out " + dir + " --preset " + preset + " > /dev/null";
  state.SetLabel(s.name + ", preset " + preset + ", cdkf track beside the in-process pipeline");
  using Clock = std::chrono::steady_clock;
  double process_s = 0, pipeline_s = 0, process_cpu_s = 0;
  auto children_cpu = [] {
    rusage u{};
    ::getrusage(RUSAGE_CHILDREN, &u);
    auto seconds = [](const timeval& t) {
      return static_cast<double>(t.tv_sec) + t.tv_usec * 1e-6;
    };
    return seconds(u.ru_utime) + seconds(u.ru_stime);
  };
  for (auto _ : state) {
    const Clock::time_point t0 = Clock::now();
    int next_id = 1;
    for (const auto& agents : s.dets)
      benchmark::DoNotOptimize(tracker::TrackSequence(params, agents, &next_id));
    const Clock::time_point t1 = Clock::now();
    const double cpu0 = children_cpu();
    if (std::system(command.c_str()) != 0) {
      state.SkipWithError(("failed: " + command).c_str());
      break;
    }
    const Clock::time_point t2 = Clock::now();
    process_cpu_s += children_cpu() - cpu0;
    pipeline_s += std::chrono::duration<double>(t1 - t0).count();
    process_s += std::chrono::duration<double>(t2 - t1).count();
    state.SetIterationTime(std::chrono::duration<double>(t2 - t1).count());
  }
  std::filesystem::remove_all(dir);
  if (process_s <= 0 || pipeline_s <= 0) return;
  const double frames = static_cast<double>(s.frames) * static_cast<double>(state.iterations());
  state.counters["frames/s"] = frames / process_s;
  state.counters["in_process_frames/s"] = frames / pipeline_s;
  state.counters["x_in_process"] = process_s / pipeline_s;
  state.counters["cpu_x_in_process"] = process_cpu_s / pipeline_s;
}
BENCHMARK(BM_TrackProcess)->Arg(0)->Arg(1)->UseManualTime()->Unit(benchmark::kMillisecond);

// `cdkf eval` with every metric family (issue 36): the real binary on the split's labels and the
// cdkf preset's result files (tracked and written once, outside the timing), serially
// (--jobs 1, the baseline) and on every core (--jobs 0), both timed in each iteration;
// `x_serial` is the parallel wall time over the serial one. The iteration time is the parallel
// run's (manual time).
void BM_EvalProcess(benchmark::State& state) {
  const Split& s = LoadSplit();
  const std::string root = Root();
  char dir[] = "/tmp/cdkf_bench_XXXXXX";
  if (::mkdtemp(dir) == nullptr) {
    state.SkipWithError("cannot create a temporary directory");
    return;
  }
  const tracker::CdkfParams params = *dataset::PresetByName("cdkf");
  int next_id = 1;
  for (size_t q = 0; q < s.seqmap.size(); ++q) {
    std::string text;
    const auto outputs = tracker::TrackSequence(params, s.dets[q], &next_id);
    for (size_t f = 0; f < outputs.size(); ++f)
      for (const auto& t : outputs[f])
        dataset::AppendResultLine(s.seqmap[q].first + static_cast<int>(f), t, &text);
    if (!dataset::WriteTextFile(std::string(dir) + "/" + s.seqmap[q].name + ".txt", text).ok()) {
      state.SkipWithError("cannot write the result files");
      return;
    }
  }
  const std::string command = std::string(CDKF_CLI) + " eval --labels " + root +
                              "/label --seqmap " + root + "/seqmap.txt --results " + dir +
                              " --json > /dev/null --jobs ";
  state.SetLabel(s.name + ", cdkf results, every metric family, --jobs 0 beside --jobs 1");
  using Clock = std::chrono::steady_clock;
  double serial_s = 0, parallel_s = 0;
  for (auto _ : state) {
    const Clock::time_point t0 = Clock::now();
    const int serial = std::system((command + "1").c_str());
    const Clock::time_point t1 = Clock::now();
    const int parallel = std::system((command + "0").c_str());
    const Clock::time_point t2 = Clock::now();
    if (serial != 0 || parallel != 0) {
      state.SkipWithError(("failed: " + command).c_str());
      break;
    }
    serial_s += std::chrono::duration<double>(t1 - t0).count();
    parallel_s += std::chrono::duration<double>(t2 - t1).count();
    state.SetIterationTime(std::chrono::duration<double>(t2 - t1).count());
  }
  std::filesystem::remove_all(dir);
  if (serial_s <= 0 || parallel_s <= 0) return;
  const double frames = static_cast<double>(s.frames) * static_cast<double>(state.iterations());
  state.counters["frames/s"] = frames / parallel_s;
  state.counters["serial_frames/s"] = frames / serial_s;
  state.counters["x_serial"] = parallel_s / serial_s;
}
BENCHMARK(BM_EvalProcess)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace cdkf
