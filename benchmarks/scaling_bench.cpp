// The whole pipeline step (tracker::CdkfPipeline::Step) on synthetic scenes of growing size:
// 10, 100, 1,000 and 5,000 cars seen by each of 2, 4 and 8 agents, for the presets ab3dmot,
// graph-dbscan and cdkf. Reported time = time per frame in the steady state.
//
// The scene: N cars at constant density (one per kAreaPerCar m^2) on a square of side
// sqrt(N kAreaPerCar) that wraps around (a torus), so the density stays constant however many
// frames run; a car that crosses an edge re-enters at the opposite one, which looks to the tracker
// like a car leaving the field of view and a new one arriving. Cars move with constant velocity
// (random heading, 0-15 m/s, 10 Hz frames). Every agent sees every car with its own position noise
// (0.1 m for agent 0 up to 0.3 m for the last), yaw noise 0.05 rad, a score in [0.3, 1], plus
// max(1, N/50) false positives anywhere in the scene. Boxes are already in the ego frame
// (identity transforms).
//
// Timing: a pipeline is warmed up for kWarmupFrames frames (fewer when they would take more than
// kWarmupBudget), then every benchmark iteration is one more frame, timed alone by the thread's
// CPU time (manual time; generating a frame is outside the timing). The tracker state carries
// over from frame to frame, as in a real sequence.
//
// Cap: dense (cubic) association makes the large scenes take minutes to hours per frame (and
// the dense matrices of 8 x 5,000 boxes do not fit in memory). Each (preset, agents) row runs its
// sizes in increasing order; a size is run in process only when the two largest sizes measured
// so far in that row extrapolate (log-log slope) to less than kInProcess per frame. Any other
// size is first probed (Probe: frames 0 and 1 in a child process with an address-space limit,
// killed once a frame has used more CPU than the cap) and skipped with the measured time when a
// frame exceeds the cap. The cap is CDKF_SCALING_MAX_S seconds per frame (default 30).
//
//   build/bin/cdkf_bench --benchmark_filter=BM_Scaling
#include <benchmark/benchmark.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <map>
#include <new>
#include <numbers>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "cdkf/dataset/config.h"
#include "cdkf/tracker/cdkf_pipeline.h"

namespace cdkf {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kAreaPerCar = 200.0;   // [m^2] scene density
constexpr double kFramePeriod = 0.1;    // [s] V2V4Real's 10 Hz
constexpr int kWarmupFrames = 10;       // frames before timing starts (tracks confirmed by then)
constexpr double kWarmupBudget = 10.0;  // [s] fewer warm-up frames when they would take longer
constexpr double kInProcess = 0.1;      // [s] sizes predicted faster than this are not probed

double CapSeconds() {
  const char* cap = std::getenv("CDKF_SCALING_MAX_S");
  const double v = cap ? std::atof(cap) : 0.0;
  return v > 0 ? v : 30.0;
}

struct Car {
  Box3D box;
  double vx = 0, vz = 0;  // [m/s]
};

// A scene of N cars and its per-agent detections, frame after frame.
class Scene {
 public:
  Scene(int cars, int agents, unsigned seed)
      : side_(std::sqrt(cars * kAreaPerCar)), agents_(agents), rng_(seed) {
    std::uniform_real_distribution<double> pos(0, side_), heading(-kPi, kPi), speed(0, 15);
    std::normal_distribution<double> length(4.5, 0.3), width(1.9, 0.1), height(1.6, 0.1),
        top(-1.2, 0.2);
    for (int i = 0; i < cars; ++i) {
      Car c;
      const double yaw = heading(rng_), v = speed(rng_);
      c.box = Box3D{pos(rng_), top(rng_), pos(rng_), length(rng_), width(rng_), height(rng_), yaw};
      c.vx = v * std::cos(yaw);
      c.vz = v * std::sin(yaw);
      cars_.push_back(c);
    }
    false_positives_ = std::max(1, cars / 50);
  }

  // The next frame: every car moves on, every agent observes.
  const std::vector<tracker::AgentFrame>& Next() {
    for (Car& c : cars_) {
      c.box.x = Wrap(c.box.x + c.vx * kFramePeriod);
      c.box.z = Wrap(c.box.z + c.vz * kFramePeriod);
    }
    frame_.resize(static_cast<size_t>(agents_));
    std::normal_distribution<double> unit(0, 1);
    std::uniform_real_distribution<double> score(0.3, 1.0), fp_score(0.3, 0.5), pos(0, side_),
        heading(-kPi, kPi);
    for (int a = 0; a < agents_; ++a) {
      const double sigma = 0.1 + 0.2 * a / std::max(1, agents_ - 1);  // [m]
      std::vector<tracker::Detection>& dets = frame_[static_cast<size_t>(a)].detections;
      dets.clear();
      for (const Car& c : cars_) {
        tracker::Detection d;
        d.box = c.box;
        d.box.x += sigma * unit(rng_);
        d.box.y += 0.3 * sigma * unit(rng_);
        d.box.z += sigma * unit(rng_);
        d.box.yaw = WrapAngleAb3dmot(d.box.yaw + 0.05 * unit(rng_));
        d.score = score(rng_);
        dets.push_back(d);
      }
      for (int i = 0; i < false_positives_; ++i) {
        tracker::Detection d;
        d.box = Box3D{pos(rng_), -1.2, pos(rng_), 4.0, 1.8, 1.5, heading(rng_)};
        d.score = fp_score(rng_);
        dets.push_back(d);
      }
    }
    return frame_;
  }

  int detections_per_frame() const {
    return agents_ * (static_cast<int>(cars_.size()) + false_positives_);
  }

 private:
  double Wrap(double v) const { return v - side_ * std::floor(v / side_); }

  double side_;  // [m]
  int agents_;
  int false_positives_ = 0;
  std::mt19937 rng_;
  std::vector<Car> cars_;
  std::vector<tracker::AgentFrame> frame_;
};

// Thread CPU time of one Step [s]: on a shared machine the wall clock also counts the time other
// processes hold the core; the pipeline is single-threaded, so its CPU time is its cost.
double ThreadSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double StepSeconds(tracker::CdkfPipeline& pipeline, const std::vector<tracker::AgentFrame>& f) {
  const double start = ThreadSeconds();
  benchmark::DoNotOptimize(pipeline.Step(f));
  return ThreadSeconds() - start;
}

int WarmupFrames(double first) {
  return std::clamp(static_cast<int>(kWarmupBudget / first), 2, kWarmupFrames);
}

// The probe: frames 0 (births only) and 1 (the first with tracks) of a fresh pipeline in a child
// process, which may use kProbeMemory bytes of address space at most and sends each frame's time
// as it finishes. The child is killed as soon as a frame has used more than `cap` seconds of CPU
// (or 10 x cap of wall time), so a size that would take minutes per frame, or exhaust memory,
// costs the run at most `cap` seconds of CPU. Returns the reason to skip the size, or an empty
// string; *frame1 is frame 1's time when it finished.
constexpr rlim_t kProbeMemory = rlim_t{8} << 30;  // [B]

double ProcessCpuSeconds(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

std::string Probe(const tracker::CdkfParams& params, int cars, int agents, unsigned seed, int dets,
                  double cap, double* frame1) {
  // Without gating the tracker scores every detection-track pair.
  const char* what = params.tracker.gating ? "too slow" : "dense association";
  int fds[2];
  if (pipe(fds) != 0) return "";
  const pid_t pid = fork();
  if (pid < 0) return "";
  if (pid == 0) {
    close(fds[0]);
    const rlimit limit{kProbeMemory, kProbeMemory};
    setrlimit(RLIMIT_AS, &limit);
    try {
      Scene scene(cars, agents, seed);
      tracker::CdkfPipeline pipeline(params);
      for (int f = 0; f < 2; ++f) {
        const double t = StepSeconds(pipeline, scene.Next());
        [[maybe_unused]] const ssize_t n = write(fds[1], &t, sizeof t);
      }
    } catch (const std::bad_alloc&) {
      const double t = -1;
      [[maybe_unused]] const ssize_t n = write(fds[1], &t, sizeof t);
    }
    _exit(0);
  }
  close(fds[1]);
  clockid_t child_clock;
  const bool have_clock = clock_getcpuclockid(pid, &child_clock) == 0;
  char msg[256];
  msg[0] = 0;
  int frame = 0;
  double frame_cpu = have_clock ? ProcessCpuSeconds(child_clock) : 0;
  double frame_wall = 0;  // [s] counted in poll periods
  while (frame < 2) {
    pollfd p{fds[0], POLLIN, 0};
    const int ready = poll(&p, 1, 100);
    if (ready < 0) continue;  // interrupted
    if (ready == 0) {
      frame_wall += 0.1;
      const double used = have_clock ? ProcessCpuSeconds(child_clock) - frame_cpu : 0;
      if (used > cap || frame_wall > 10 * cap) {
        std::snprintf(msg, sizeof msg,
                      "%s: frame %d of %d detections took more than %.0f s "
                      "(measured: killed after %.1f s CPU, %.0f s wall)",
                      what, frame, dets, cap, used, frame_wall);
        break;
      }
      continue;
    }
    double t = 0;
    if (read(fds[0], &t, sizeof t) != static_cast<ssize_t>(sizeof t)) {
      std::snprintf(msg, sizeof msg, "the probe of %d detections died in frame %d", dets, frame);
      break;
    }
    if (t < 0) {
      std::snprintf(msg, sizeof msg, "%s: %d detections need more than %d GiB", what, dets,
                    static_cast<int>(kProbeMemory >> 30));
      break;
    }
    if (t > cap) {
      std::snprintf(msg, sizeof msg,
                    "%s: %d detections take %.1f s per frame (measured, frame %d) "
                    "> %.0f s cap",
                    what, dets, t, frame, cap);
      break;
    }
    if (frame == 1) *frame1 = t;
    ++frame;
    frame_cpu = have_clock ? ProcessCpuSeconds(child_clock) : 0;
    frame_wall = 0;
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  close(fds[0]);
  return msg;
}

// Time per frame measured per (preset, agents) row: detections per frame -> seconds.
std::map<std::string, std::map<int, double>>& Measured() {
  static std::map<std::string, std::map<int, double>> measured;
  return measured;
}

void BM_Scaling(benchmark::State& state, const std::string& preset, int agents) {
  const int cars = static_cast<int>(state.range(0));
  const double cap = CapSeconds();
  const tracker::CdkfParams params = *dataset::PresetByName(preset);
  const unsigned seed = 1000u * static_cast<unsigned>(agents) + static_cast<unsigned>(cars);
  Scene scene(cars, agents, seed);
  const int dets = scene.detections_per_frame();
  state.SetComplexityN(dets);
  state.SetLabel(preset + ", " + std::to_string(agents) + " agents x " + std::to_string(cars) +
                 " cars");

  // Extrapolate from the two largest sizes measured in this row. Only sizes predicted to be
  // fast skip the probe; whether a size is skipped is always measured, never extrapolated (the
  // cost of a stage can jump: the dense Laplacian's far weights underflow to subnormals past
  // ~1,000 nodes).
  const std::string key = preset + "/" + std::to_string(agents);
  const std::map<int, double>& row = Measured()[key];
  double predicted = -1;  // [s] per frame; < 0: no prediction
  if (row.size() >= 2) {
    const auto hi = std::prev(row.end()), lo = std::prev(hi);
    const double slope = std::max(1.0, std::log(hi->second / lo->second) /
                                           std::log(static_cast<double>(hi->first) / lo->first));
    predicted = hi->second * std::pow(static_cast<double>(dets) / hi->first, slope);
  }
  if (predicted < 0 || predicted > kInProcess) {
    double frame1 = 0;
    std::string skip = Probe(params, cars, agents, seed, dets, cap, &frame1);
    if (frame1 > 0) Measured()[key][dets] = frame1;
    if (!skip.empty()) {
      if (predicted > 0)
        skip += " (extrapolated: " + std::to_string(std::lround(predicted)) + " s)";
      state.SkipWithError(skip.c_str());
      return;
    }
  }

  tracker::CdkfPipeline pipeline(params);
  StepSeconds(pipeline, scene.Next());                       // frame 0: births only
  const double first = StepSeconds(pipeline, scene.Next());  // the first frame with tracks
  const int warmup = WarmupFrames(first);
  for (int f = 2; f < warmup; ++f) StepSeconds(pipeline, scene.Next());
  double total = 0;
  int64_t frames = 0;
  for (auto _ : state) {
    state.PauseTiming();  // generating the frame is not part of the CPU time either
    const std::vector<tracker::AgentFrame>& frame = scene.Next();
    state.ResumeTiming();
    const double s = StepSeconds(pipeline, frame);
    state.SetIterationTime(s);
    total += s;
    ++frames;
  }
  const double per_frame = total / static_cast<double>(frames);
  Measured()[key][dets] = per_frame;
  state.counters["dets_per_frame"] = dets;
  state.counters["s_per_frame"] = per_frame;
  state.counters["us_per_det"] = per_frame / dets * 1e6;
  state.counters["frames_per_s"] = 1.0 / per_frame;
  state.counters["warmup_frames"] = warmup;
}

[[maybe_unused]] const bool kRegistered = [] {
  for (const char* preset : {"ab3dmot", "graph-dbscan", "cdkf"}) {
    for (int agents : {2, 4, 8}) {
      const std::string name =
          std::string("BM_Scaling/") + preset + "/agents:" + std::to_string(agents);
      benchmark::RegisterBenchmark(name.c_str(), BM_Scaling, std::string(preset), agents)
          ->ArgName("cars")
          ->Arg(10)
          ->Arg(100)
          ->Arg(1000)
          ->Arg(5000)
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond)
          ->Complexity(benchmark::oAuto);
    }
  }
  return true;
}();

}  // namespace
}  // namespace cdkf
