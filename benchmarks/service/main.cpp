// cdkf_service_bench: cdkf-server end to end on loopback, and the limits it is built from, all
// measured in one run on one payload (the batches `cdkf submit` sends for a data set, built by
// the client's own protocol::BuildWireFrames). The phases, in the order of the table kPhases
// below (one file each, declared in phases.h):
//
//   tracking    tracker::TrackSequence alone on the same frames and preset: no I/O, one thread;
//               also batch by batch (CdkfPipeline::Step on each batch's frames) for a latency floor
//   in-process  TrackingService::SubmitBatch / EndRun on a temp database, wired as cdkf-server
//               wires it: the server's own work (validation, tracking, per-frame metrics,
//               encoding, commit; the evaluation)
//   sqlite      RunStore::CommitBatch of the same rows (frames + tracks, read back from an
//               in-process run) and the same input (storage/input_codec.h EncodeInput): the
//               database
//   dds         the same FrameBatches through cdkf's client Session (client/rpc.h) to an echo
//               peer process (this program with --echo) that acks each batch at once: the
//               transport with the same client code, QoS and sizes
//   service     the real cdkf-server with 1 and N clients (threads, one Session each); with
//               --baseline-server PATH a second server too, each configuration on both servers
//               one after the other, and the new server's figures over the baseline's per cycle
//
// dds and service run with a window of 1 (one batch in flight: the round trip) and with
// --window W (as `cdkf submit`: throughput). Frames per second are frames acknowledged over the
// wall time from the first batch sent to the last ack, the BeginRun / EndRun requests between
// runs included; "stream" figures count only the time a batch stream is open. The latency of a
// batch is send -> ack: Session::Stream sends batch j as soon as the (j - W + 1)-th ack has been
// handled, so its send time is that ack's callback time (the first W: the start of the stream);
// exact within the microseconds the callbacks of one Take take. Each session first streams a
// one-batch run, untimed, so that DDS discovery of the batch topic is not measured.
//
// The machine is shared, so every measurement runs in --cycles cycles, one after the other
// within a cycle; a ratio is computed per cycle (same load) and the median is reported. CPU time
// (of this thread, of the server or echo process, of the clients) is reported too: it moves far
// less with the load than wall time. The server's resident memory is read after each cycle.
// Speed is reported here, never asserted.
//
//   build-svc/bin/cdkf_service_bench [--data DIR] [--repeat R] [--cycles C] [--json FILE]
//                                    [--baseline-server OLD/cdkf-server]
//   build-svc/bin/cdkf_service_bench --scaling 3 --server-store postgresql://...
//   (scaling_phase.cpp) build-svc/bin/cdkf_service_bench --help
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/dataset/config.h"
#include "cdkf/support/proc.h"
#include "cdkf/support/process.h"
#include "echo.h"
#include "phases.h"
#include "report.h"

namespace cdkf::bench {
namespace {

namespace fs = std::filesystem;
using support::ChildProcess;
using support::ProcStatusKb;
using support::ReadFile;

// The phases in the order a cycle runs them (and their warm-ups run before the first cycle).
const Phase kPhases[] = {
    {"tracking", "tracker::TrackSequence alone, and CdkfPipeline::Step batch by batch",
     WarmUpTracking, MeasureTracking},
    {"in-process", "TrackingService::SubmitBatch / EndRun in process, no DDS", WarmUpInProcess,
     MeasureInProcess},
    {"sqlite", "RunStore::CommitBatch of the same rows and blobs", nullptr, MeasureSqlite},
    {"dds", "the batches through client::Session to an echo peer", WarmUpDds, MeasureDds},
    {"service", "cdkf-server (and --baseline-server) with 1 and N clients", WarmUpService,
     MeasureService},
};

// How long a peer has after SIGTERM before it is killed.
constexpr std::chrono::seconds kStopGrace{20};

json Machine() {
  std::string model;
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  std::string load = ReadFile("/proc/loadavg");
  if (!load.empty() && load.back() == '\n') load.pop_back();
  std::time_t t = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof(date), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return {{"nproc", static_cast<int>(std::thread::hardware_concurrency())},
          {"cpu", model},
          {"loadavg", load},
          {"date", date}};
}

std::string SelfPath() {
  std::error_code ec;
  return fs::read_symlink("/proc/self/exe", ec).string();
}

}  // namespace

void Bench::RecordMemory(const std::string& after, int64_t frames) {
  processed += frames;
  memory.push_back({{"after", after},
                    {"frames_processed", processed},
                    {"vm_rss_kb", ProcStatusKb(server.pid, "VmRSS")},
                    {"vm_hwm_kb", ProcStatusKb(server.pid, "VmHWM")}});
}

namespace {

void PrintStart(const json& machine) {
  std::printf("cdkf_service_bench  %s  nproc %d  %s\n  loadavg at start: %s\n",
              machine["date"].get<std::string>().c_str(), machine["nproc"].get<int>(),
              machine["cpu"].get<std::string>().c_str(),
              machine["loadavg"].get<std::string>().c_str());
}

void PrintPayload(const Options& o, const Payload& payload) {
  const double nb = static_cast<double>(payload.batches.size());
  std::printf(
      "  payload: %s: %zu sequences, %lld frames, %zu agents, %.1f detections and %.1f "
      "ground-truth boxes per frame;\n  %zu batches of %d frames (%.1f KB each as "
      "stored input), preset %s, window %d; %d cycles of %d runs per client and "
      "configuration; cdkf-server --workers %d\n\n",
      payload.dir.c_str(), payload.seqmap.size(), static_cast<long long>(payload.frames),
      payload.agent_names.size(),
      static_cast<double>(payload.detections) / static_cast<double>(payload.frames),
      static_cast<double>(payload.gt_boxes) / static_cast<double>(payload.frames),
      payload.batches.size(), o.batch, static_cast<double>(EncodedBytes(payload)) / 1024.0 / nb,
      o.preset.c_str(), o.window, o.cycles, o.repeat, o.workers);
  std::fflush(stdout);
}

// The temp folder removed, unless --keep.
void RemoveTemp(const Bench& b, bool say_kept) {
  std::error_code ec;
  if (!b.o.keep) {
    fs::remove_all(b.tmp, ec);
  } else if (say_kept) {
    std::printf("  kept %s\n", b.tmp.c_str());
  }
}

// The echo peer (this program with --echo) on b.echo's partition, started and ready.
std::unique_ptr<ChildProcess> StartEcho(Bench& b) {
  const Options& o = b.o;
  std::vector<std::string> args = {"--echo", "--domain", std::to_string(o.domain), "--partition",
                                   b.echo.dds.partition};
  if (!o.dds_config.empty()) args.insert(args.end(), {"--dds-config", o.dds_config});
  const std::string log = (b.tmp / "echo.log").string();
  auto echo = std::make_unique<ChildProcess>(SelfPath(), args, log, log);
  if (!echo->WaitForLog("echo ready", std::chrono::seconds(20))) {
    Die("the echo peer did not start: " + ReadFile(log));
  }
  b.echo.pid = echo->pid();
  return echo;
}

// --dds-only: the DDS echo configurations alone, every cycle, then pooled.
int RunDdsOnly(Bench& b, ChildProcess* echo) {
  WarmUpDds(b);
  std::vector<std::vector<PhaseResult>> by_config(4);
  for (int c = 0; c < b.o.cycles; ++c) {
    Cycle cy;
    cy.index = c;
    MeasureDds(b, &cy);
    for (size_t i = 0; i < 4; ++i) by_config[i].push_back(std::move(cy.dds[i]));
  }
  for (size_t i = 0; i < 4; ++i) {
    PrintPhase((std::string("dds echo, ") + kConfigLabels[i]).c_str(), Merge(by_config[i]));
  }
  (void)echo->Stop(kStopGrace);
  std::error_code ec;
  fs::remove_all(b.tmp, ec);
  return 0;
}

// `program` on the database `db` in the temp folder and `peer`'s partition (PostgreSQL with
// `store`), logging to `log`; exits when it does not start.
std::unique_ptr<ChildProcess> StartServer(const Bench& b, const std::string& program,
                                          const std::string& db, const std::string& log, Peer* peer,
                                          const std::string& store) {
  const Options& o = b.o;
  std::vector<std::string> args = {
      "--db",        (b.tmp / db).string(), "--domain",  std::to_string(o.domain),
      "--partition", peer->dds.partition,   "--workers", std::to_string(o.workers)};
  if (!store.empty()) args.insert(args.end(), {"--store", store});
  if (!o.dds_config.empty()) args.insert(args.end(), {"--dds-config", o.dds_config});
  const std::string log_path = (b.tmp / log).string();
  auto child = std::make_unique<ChildProcess>(program, args, log_path, log_path);
  if (!child->WaitForLog("serving on", std::chrono::seconds(20))) {
    Die(program + " did not start: " + ReadFile(log_path));
  }
  peer->pid = child->pid();
  return child;
}

// The warm-ups, then every phase in every cycle; the server's memory after each cycle, and its
// largest sampled VmRSS in *peak_sampled_kb.
std::vector<Cycle> RunCycles(Bench& b, long* peak_sampled_kb) {
  for (const Phase& phase : kPhases) {
    if (phase.warm_up != nullptr) phase.warm_up(b);
  }
  std::vector<Cycle> cycles;
  support::RssSampler sampler(b.server.pid);
  for (int c = 0; c < b.o.cycles; ++c) {
    Cycle cy;
    cy.index = c;
    for (const Phase& phase : kPhases) phase.measure(b, &cy);
    int64_t frames = 0;
    for (const PhaseResult& p : cy.service) frames += p.frames;
    b.RecordMemory("cycle " + std::to_string(c + 1), frames);
    cy.loadavg = Machine()["loadavg"].get<std::string>();
    cycles.push_back(std::move(cy));
  }
  *peak_sampled_kb = sampler.max_kb();
  return cycles;
}

// Every phase against the real server(s): the peers started, the warm-ups and the cycles run,
// then the tables, and the JSON with --json.
int RunService(Bench& b, std::unique_ptr<ChildProcess> echo, const json& machine) {
  const Options& o = b.o;
  auto server = StartServer(b, o.server, "server.sqlite", "server.log", &b.server, o.server_store);
  std::unique_ptr<ChildProcess> baseline;
  if (!o.baseline_server.empty()) {
    baseline =
        StartServer(b, o.baseline_server, "baseline.sqlite", "baseline.log", &b.baseline, "");
  }
  // Read the servers' stage histograms before and after each service configuration.
  const std::shared_ptr<client::Session> stages_session = ConnectStatusSession(b.server.dds);
  b.server.stages = stages_session.get();
  std::shared_ptr<client::Session> baseline_stages;
  if (baseline) {
    baseline_stages = ConnectStatusSession(b.baseline.dds);
    b.baseline.stages = baseline_stages.get();
  }
  Report r;
  r.machine = machine;
  r.cycles = RunCycles(b, &r.memory.peak_sampled_kb);
  r.memory.hwm_kb = ProcStatusKb(b.server.pid, "VmHWM");
  const long baseline_hwm_kb = baseline ? ProcStatusKb(b.baseline.pid, "VmHWM") : -1;
  r.memory.server_exit = server->Stop(kStopGrace);
  const int baseline_exit = baseline ? baseline->Stop(kStopGrace) : 0;
  (void)echo->Stop(kStopGrace);

  r.pooled = PoolCycles(r.cycles, b);
  PrintLimits(b, r.pooled);
  PrintOverDds(o, r.pooled);
  PrintPerCycle(r.cycles);
  PrintMemory(b, &r.memory);
  r.ratios = PrintRatios(o, r.cycles, r.pooled);
  r.cpu_over_tracking = PrintTargets(o, r.cycles, r.pooled, r.ratios);
  if (baseline) r.baseline = PrintBaselineComparison(o, r.cycles, baseline_hwm_kb, baseline_exit);
  r.machine_end = Machine();
  std::printf("  loadavg at end: %s\n", r.machine_end["loadavg"].get<std::string>().c_str());
  if (!o.json_path.empty()) WriteJson(b, r);
  RemoveTemp(b, /*say_kept=*/true);
  return 0;
}

int Main(const Options& o) {
  const json machine = Machine();
  PrintStart(machine);
  if (!fs::exists(o.server)) Die("no cdkf-server at " + o.server + " (give --server PATH)");
  char tmpl[] = "/tmp/cdkf-service-bench-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) Die("cannot create a temp folder");
  if (!o.baseline_server.empty() && !fs::exists(o.baseline_server)) {
    Die("no cdkf-server at " + o.baseline_server + " (--baseline-server)");
  }
  Bench b;
  b.o = o;
  b.tmp = tmpl;
  b.payload = LoadPayload(o.data, o.batch);
  auto params = dataset::PresetByName(o.preset);
  if (!params.ok()) Die(params.status().ToString());
  b.params = *params;
  PrintPayload(o, b.payload);
  if (o.scaling > 0) {
    const int code = RunScaling(b, o.scaling, machine);
    RemoveTemp(b, /*say_kept=*/false);
    return code;
  }
  // The peers: the echo and the server(s), all started once and idle between their phases.
  b.echo.dds = {o.dds_config, o.domain, "cdkf-bench-echo-" + std::to_string(::getpid())};
  b.server.dds = {o.dds_config, o.domain, "cdkf-bench-" + std::to_string(::getpid())};
  b.baseline.dds = {o.dds_config, o.domain, "cdkf-bench-baseline-" + std::to_string(::getpid())};
  std::unique_ptr<ChildProcess> echo = StartEcho(b);
  if (o.dds_only) return RunDdsOnly(b, echo.get());
  return RunService(b, std::move(echo), machine);
}

}  // namespace
}  // namespace cdkf::bench

int main(int argc, char** argv) {
  cdkf::bench::Options o;
  CLI::App app{
      "cdkf_service_bench: cdkf-server end to end and its DDS, SQLite and tracking "
      "limits on one payload"};
  app.add_option("--data", o.data,
                 "Data set (detection/ego, detection/<agent>, label/, seqmap.txt)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--preset", o.preset, "Tracker preset");
  app.add_option("--batch", o.batch, "Frames per batch")->check(CLI::Range(1, 1024));
  app.add_option("--window", o.window, "Batches in flight in the throughput phases")
      ->check(CLI::Range(1, 256));
  app.add_option("--repeat", o.repeat, "Runs of the data set per client, configuration and cycle")
      ->check(CLI::Range(1, 100000));
  app.add_option("--cycles", o.cycles, "Cycles of every measurement (server RSS after each)")
      ->check(CLI::Range(2, 10000));
  app.add_option("--clients", o.clients, "Clients of the multi-client phases")
      ->check(CLI::Range(1, 24));
  app.add_option("--workers", o.workers, "cdkf-server --workers")->check(CLI::Range(1, 64));
  app.add_option("--domain", o.domain, "DDS domain id");
  app.add_option("--dds-config", o.dds_config, "Cyclone DDS XML configuration (default: loopback)");
  app.add_option("--server", o.server, "cdkf-server binary");
  app.add_option("--baseline-server", o.baseline_server,
                 "A second cdkf-server binary (e.g. built from an older commit): the service "
                 "phases run on both, back to back, and report new / baseline per cycle");
  app.add_option("--server-store", o.server_store,
                 "Run --server on this PostgreSQL database (its --store URI); the baseline server "
                 "stays on SQLite, so the ratios are PostgreSQL / SQLite");
  app.add_option("--json", o.json_path, "Write every figure as JSON to this file");
  app.add_flag("--keep", o.keep, "Keep the temp folder (databases, logs)");
  app.add_flag("--dds-only", o.dds_only, "Measure only the DDS echo configurations");
  app.add_option("--scaling", o.scaling,
                 "Only compare 1 server on SQLite with 1..N cdkf-servers sharing the "
                 "--server-store database (--shared), with each part's CPU per frame and the "
                 "projection per added machine (scaling_phase.cpp)")
      ->check(CLI::Range(1, 8));
  app.add_flag("--echo", o.echo, "Internal: run as the DDS echo peer");
  app.add_option("--partition", o.partition, "Internal: the echo peer's partition");
  std::string phases = "Phases, in the order of each cycle:";
  for (const cdkf::bench::Phase& p : cdkf::bench::kPhases)
    phases += std::string("\n  ") + p.name + ": " + p.measures;
  app.footer(phases);
  CLI11_PARSE(app, argc, argv);
  if (o.echo) return cdkf::bench::RunEcho(o);
  return cdkf::bench::Main(o);
}
