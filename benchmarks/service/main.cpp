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
//               in-process run) and the same input (storage/input_codec.h EncodeInput): the database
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
//   build-svc/bin/cdkf_service_bench --scaling 3 --server-store postgresql://... (scaling_phase.cpp)
//   build-svc/bin/cdkf_service_bench --help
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

int Main(const Options& o) {
  const json machine = Machine();
  std::printf("cdkf_service_bench  %s  nproc %d  %s\n  loadavg at start: %s\n",
              machine["date"].get<std::string>().c_str(), machine["nproc"].get<int>(),
              machine["cpu"].get<std::string>().c_str(),
              machine["loadavg"].get<std::string>().c_str());
  if (!fs::exists(o.server)) Die("no cdkf-server at " + o.server + " (give --server PATH)");
  char tmpl[] = "/tmp/cdkf-service-bench-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) Die("cannot create a temp folder");
  const fs::path tmp = tmpl;

  if (!o.baseline_server.empty() && !fs::exists(o.baseline_server)) {
    Die("no cdkf-server at " + o.baseline_server + " (--baseline-server)");
  }

  Bench b;
  b.o = o;
  b.tmp = tmp;
  b.payload = LoadPayload(o.data, o.batch);
  const Payload& payload = b.payload;
  auto params = dataset::PresetByName(o.preset);
  if (!params.ok()) Die(params.status().ToString());
  b.params = *params;
  size_t bytes = 0;
  for (const auto& e : payload.encoded) {
    bytes += e.manifest.size();
    for (const auto& part : e.parts) bytes += part.data.size();
  }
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
      payload.batches.size(), o.batch, static_cast<double>(bytes) / 1024.0 / nb, o.preset.c_str(),
      o.window, o.cycles, o.repeat, o.workers);
  std::fflush(stdout);

  if (o.scaling > 0) {
    const int code = RunScaling(b, o.scaling, machine);
    if (!o.keep) {
      std::error_code ec;
      fs::remove_all(tmp, ec);
    }
    return code;
  }

  // The peers: the echo and the server(s), all started once and idle between their phases.
  b.echo.dds = {o.dds_config, o.domain, "cdkf-bench-echo-" + std::to_string(::getpid())};
  b.server.dds = {o.dds_config, o.domain, "cdkf-bench-" + std::to_string(::getpid())};
  b.baseline.dds = {o.dds_config, o.domain, "cdkf-bench-baseline-" + std::to_string(::getpid())};
  std::vector<std::string> echo_args = {"--echo", "--domain", std::to_string(o.domain),
                                        "--partition", b.echo.dds.partition};
  auto server_args = [&](const std::string& db, const std::string& partition,
                         const std::string& store) {
    std::vector<std::string> a = {
        "--db",        (tmp / db).string(), "--domain",  std::to_string(o.domain),
        "--partition", partition,           "--workers", std::to_string(o.workers)};
    if (!store.empty()) a.insert(a.end(), {"--store", store});
    if (!o.dds_config.empty()) a.insert(a.end(), {"--dds-config", o.dds_config});
    return a;
  };
  if (!o.dds_config.empty()) echo_args.insert(echo_args.end(), {"--dds-config", o.dds_config});
  const std::string echo_log = (tmp / "echo.log").string();
  auto echo = std::make_unique<ChildProcess>(SelfPath(), echo_args, echo_log, echo_log);
  if (!echo->WaitForLog("echo ready", std::chrono::seconds(20))) {
    Die("the echo peer did not start: " + ReadFile(echo_log));
  }
  b.echo.pid = echo->pid();
  if (o.dds_only) {
    WarmUpDds(b);
    std::vector<std::vector<PhaseResult>> by_config(4);
    for (int c = 0; c < o.cycles; ++c) {
      Cycle cy;
      cy.index = c;
      MeasureDds(b, &cy);
      for (size_t i = 0; i < 4; ++i) by_config[i].push_back(std::move(cy.dds[i]));
    }
    const char* labels[] = {"round trip", "throughput", "round trip", "throughput"};
    for (size_t i = 0; i < 4; ++i) {
      PrintPhase((std::string("dds echo, ") + labels[i]).c_str(), Merge(by_config[i]));
    }
    (void)echo->Stop(kStopGrace);
    std::error_code ec;
    fs::remove_all(tmp, ec);
    return 0;
  }
  // A server on `db` and `peer`'s partition, logging to `log`; exits when it does not start.
  auto start_server = [&](const std::string& program, const std::string& db, const std::string& log,
                          Peer* peer, const std::string& store) {
    const std::string log_path = (tmp / log).string();
    auto child = std::make_unique<ChildProcess>(
        program, server_args(db, peer->dds.partition, store), log_path, log_path);
    if (!child->WaitForLog("serving on", std::chrono::seconds(20))) {
      Die(program + " did not start: " + ReadFile(log_path));
    }
    peer->pid = child->pid();
    return child;
  };
  auto server = start_server(o.server, "server.sqlite", "server.log", &b.server, o.server_store);
  std::unique_ptr<ChildProcess> baseline;
  if (!o.baseline_server.empty()) {
    baseline = start_server(o.baseline_server, "baseline.sqlite", "baseline.log", &b.baseline, "");
  }
  // Read the servers' stage histograms before and after each service configuration.
  const std::shared_ptr<client::Session> stages_session = ConnectStatusSession(b.server.dds);
  b.server.stages = stages_session.get();
  std::shared_ptr<client::Session> baseline_stages;
  if (baseline) {
    baseline_stages = ConnectStatusSession(b.baseline.dds);
    b.baseline.stages = baseline_stages.get();
  }
  const pid_t sp = b.server.pid;

  // Warm-up: caches, allocator pools, DDS matching, the server's first run.
  for (const Phase& phase : kPhases)
    if (phase.warm_up != nullptr) phase.warm_up(b);

  std::vector<Cycle> cycles;
  long peak_sampled_kb = 0;
  {
    support::RssSampler sampler(sp);
    for (int c = 0; c < o.cycles; ++c) {
      Cycle cy;
      cy.index = c;
      for (const Phase& phase : kPhases) phase.measure(b, &cy);
      int64_t frames = 0;
      for (const PhaseResult& p : cy.service) frames += p.frames;
      b.RecordMemory("cycle " + std::to_string(c + 1), frames);
      cy.loadavg = Machine()["loadavg"].get<std::string>();
      cycles.push_back(std::move(cy));
    }
    peak_sampled_kb = sampler.max_kb();
  }
  const long hwm_kb = ProcStatusKb(sp, "VmHWM");
  const long baseline_hwm_kb = baseline ? ProcStatusKb(b.baseline.pid, "VmHWM") : -1;
  const int server_exit = server->Stop(kStopGrace);
  const int baseline_exit = baseline ? baseline->Stop(kStopGrace) : 0;
  (void)echo->Stop(kStopGrace);
  const json& memory = b.memory;
  const std::vector<std::vector<storage::FrameRow>>& rows = b.rows;
  int sqlite_slow = 0;
  std::vector<double> get_run;
  for (const Cycle& cy : cycles) {
    sqlite_slow += cy.sqlite_slow;
    get_run.insert(get_run.end(), cy.get_run_ms.begin(), cy.get_run_ms.end());
  }

  // Pooled over the cycles.
  auto pool_offline = [&](OfflineResult Cycle::*m) {
    std::vector<OfflineResult> v;
    for (const Cycle& c : cycles) v.push_back(c.*m);
    return Pool(v);
  };
  const OfflineResult tracking = pool_offline(&Cycle::tracking);
  const OfflineResult track_batch = pool_offline(&Cycle::track_batch);
  const OfflineResult submit = pool_offline(&Cycle::submit);
  const OfflineResult end_run = pool_offline(&Cycle::end_run);
  const OfflineResult commit = pool_offline(&Cycle::commit);
  auto pool_phase = [&](bool svc, size_t i) {
    std::vector<PhaseResult> v;
    for (const Cycle& c : cycles) v.push_back((svc ? c.service : c.dds)[i]);
    return Merge(v);
  };
  std::vector<PhaseResult> dds, service;
  for (size_t i = 0; i < 4; ++i) {
    dds.push_back(pool_phase(false, i));
    service.push_back(pool_phase(true, i));
  }
  const Stats get_run_stats = Summarize(get_run);
  const Stats encode = EncodeCost(payload, std::max(1, o.repeat));
  const double serial = 1.0 / (1.0 / tracking.fps + 1.0 / commit.fps);
  const double track_cpu = PerFrameMs(tracking.cpu_s, tracking.frames);

  std::printf(
      "Limits on the same frames, rows and batches (all cycles)  frames/s  CPU ms/frame  "
      "p50 / p99 [ms]\n");
  std::printf(
      "  tracking alone (TrackSequence, preset %s, 1 thread)   %9.0f %13.4f  %.4f / "
      "%.4f per frame\n",
      o.preset.c_str(), tracking.fps, track_cpu, tracking.per_unit.p50, tracking.per_unit.p99);
  std::printf(
      "  tracking alone, batch by batch (CdkfPipeline::Step)   %9.0f %13.4f  %.3f / "
      "%.3f per batch\n",
      track_batch.fps, PerFrameMs(track_batch.cpu_s, track_batch.frames), track_batch.per_unit.p50,
      track_batch.per_unit.p99);
  std::printf(
      "  sqlite alone (RunStore::CommitBatch of %d frames)      %9.0f %13.4f  %.3f / %.3f "
      "per commit; %d of %zu over 5 ms\n",
      o.batch, commit.fps, PerFrameMs(commit.cpu_s, commit.frames), commit.per_unit.p50,
      commit.per_unit.p99, sqlite_slow, commit.per_unit.n);
  std::printf(
      "  dds alone, 1 client (echo peer, window %d)             %9.0f %13.4f  see "
      "below\n",
      o.window, dds[1].fps, PerFrameMs(dds[1].peer_cpu_s, dds[1].frames));
  std::printf(
      "  dds alone, %d clients (echo peer, window %d)            %9.0f %13.4f  see "
      "below\n",
      o.clients, o.window, dds[3].fps, PerFrameMs(dds[3].peer_cpu_s, dds[3].frames));
  std::printf("The server's own work, in process (no DDS)\n");
  std::printf(
      "  TrackingService::SubmitBatch                          %9.0f %13.4f  %.3f / %.3f "
      "per batch\n",
      submit.fps, PerFrameMs(submit.cpu_s, submit.frames), submit.per_unit.p50,
      submit.per_unit.p99);
  std::printf(
      "  TrackingService::EndRun (evaluation, %3lld-frame run)   %9.0f %13.4f  %.2f / "
      "%.2f per run\n",
      static_cast<long long>(payload.frames), end_run.fps,
      PerFrameMs(end_run.cpu_s, end_run.frames), end_run.per_unit.p50, end_run.per_unit.p99);
  std::printf("  tracking + sqlite in series (computed)                %9.0f\n", serial);
  std::printf(
      "  (EncodeInput %.3f / %.3f ms and GetRun %.3f / %.3f ms per batch; %.1f track "
      "rows per batch)\n\n",
      encode.p50, encode.p99, get_run_stats.p50, get_run_stats.p99, [&] {
        int64_t t = 0;
        for (const auto& b : rows)
          for (const auto& f : b) t += static_cast<int64_t>(f.track_rows.size());
        return static_cast<double>(t) / nb;
      }());

  std::printf(
      "Over DDS on loopback   clients win  frames  frames/s  stream/s  lat p50  lat p99  "
      "lat max  peer CPU  client CPU\n");
  std::printf(
      "                                           (wall)                [ms]     [ms]    "
      " [ms] [ms/frame] [ms/frame]\n");
  const char* labels[] = {"round trip", "throughput", "round trip", "throughput"};
  for (size_t i = 0; i < 4; ++i)
    PrintPhase((std::string("dds echo, ") + labels[i]).c_str(), dds[i]);
  for (size_t i = 0; i < 4; ++i)
    PrintPhase((std::string("service, ") + labels[i]).c_str(), service[i]);
  const PhaseResult& s1 = service[1];
  const PhaseResult& sn = service[3];
  std::printf(
      "  (frames/s: wall, from the first batch to the last ack, with the BeginRun/EndRun "
      "requests between runs; stream/s: only\n   while a stream is open; latency: send -> "
      "ack of each batch. Service EndRun p50 %.1f / p99 %.1f ms with 1 client,\n   %.1f / "
      "%.1f ms with %d; BeginRun p99 %.2f ms with %d)\n\n",
      s1.end.p50, s1.end.p99, sn.end.p50, sn.end.p99, o.clients, sn.begin.p99, o.clients);

  if (!service[0].stages.empty()) {
    std::printf(
        "Inside the server (its status reply's stage histograms; a quantile is its bucket's bound, "
        "at most 19 %% high)\n"
        "  per batch, p50 / p99 [ms]  clients win  queue           track           commit queue    "
        "commit          server total\n");
    // A phase's histogram of `stage`, or null when the server reported none.
    auto stage_of = [](const PhaseResult& p, const char* stage) {
      auto it = p.stages.find(stage);
      return it == p.stages.end() ? nullptr : &it->second;
    };
    for (size_t i = 0; i < 4; ++i) {
      const PhaseResult& p = service[i];
      std::string cols;
      for (const char* stage : {"queue", "track", "commit_queue", "commit", "batch"}) {
        char cell[40];
        if (const auto* h = stage_of(p, stage)) {
          std::snprintf(cell, sizeof(cell), "  %6.3f / %6.3f", h->QuantileMs(0.5),
                        h->QuantileMs(0.99));
        } else {
          std::snprintf(cell, sizeof(cell), "  %-14s", "-");
        }
        cols += cell;
      }
      std::printf("  service, %-16s %7d %3d%s\n", labels[i], p.clients, p.window, cols.c_str());
    }
    auto stage_p = [&](const PhaseResult& p, const char* stage, double q) {
      const auto* h = stage_of(p, stage);
      return h == nullptr ? 0.0 : h->QuantileMs(q);
    };
    std::printf(
        "  (queue: taken from DDS -> a worker starts it; track: validation and tracking; commit "
        "queue: -> the committer takes it;\n   commit: SQLite commit and ack; server total: taken "
        "-> ack. EndRun: evaluation p50 %.2f / p99 %.2f ms, taken -> reply\n   p50 %.2f / p99 "
        "%.2f ms with %d clients)\n\n",
        stage_p(sn, "evaluate", 0.5), stage_p(sn, "evaluate", 0.99), stage_p(sn, "end_run", 0.5),
        stage_p(sn, "end_run", 0.99), o.clients);
  }

  std::printf(
      "Per cycle  tracking    sqlite  dds 1c-wW  dds Nc-wW  svc 1c-wW  svc Nc-wW  "
      "[frames/s; svc: wall]   loadavg after\n");
  for (size_t c = 0; c < cycles.size(); ++c) {
    const Cycle& cy = cycles[c];
    std::printf("  %2zu %11.0f %9.0f %10.0f %10.0f %10.0f %10.0f   %s\n", c + 1, cy.tracking.fps,
                cy.commit.fps, cy.dds[1].fps, cy.dds[3].fps, cy.service[1].wall_fps,
                cy.service[3].wall_fps, cy.loadavg.c_str());
  }
  std::printf("\n");
  // The batch p99 of each cycle: a p99 is set by the few slowest batches, so one stall (of the
  // machine or of the server) moves it; the spread over the cycles shows how far.
  std::printf("Per cycle, batch p99 [ms]  svc 1c-w1  svc 1c-wW  svc Nc-w1  svc Nc-wW\n");
  for (size_t c = 0; c < cycles.size(); ++c) {
    const Cycle& cy = cycles[c];
    std::printf("  %2zu %33.2f %10.2f %10.2f %10.2f\n", c + 1, cy.service[0].latency.p99,
                cy.service[1].latency.p99, cy.service[2].latency.p99, cy.service[3].latency.p99);
  }
  std::printf("\n");

  std::printf("Server memory                         frames  VmRSS [MB]  VmHWM [MB]\n");
  for (const json& m : memory) {
    std::printf("  %-32s %9lld %10.1f %11.1f\n", m["after"].get<std::string>().c_str(),
                static_cast<long long>(m["frames_processed"].get<int64_t>()),
                m["vm_rss_kb"].get<long>() / 1024.0, m["vm_hwm_kb"].get<long>() / 1024.0);
  }
  // Growth from the end of cycle 1 (allocator pools and SQLite's page cache warm) to the end.
  const json& m1 = memory[2];
  const json& ml = memory.back();
  const double grow_kb =
      static_cast<double>(ml["vm_rss_kb"].get<long>() - m1["vm_rss_kb"].get<long>());
  const double grow_frames = static_cast<double>(ml["frames_processed"].get<int64_t>() -
                                                 m1["frames_processed"].get<int64_t>());
  const double grow_per_1000 = grow_frames > 0 ? grow_kb / grow_frames * 1000 : 0.0;
  std::printf(
      "  peak sampled VmRSS %.1f MB, VmHWM %.1f MB; VmRSS from cycle 1 to cycle %d: "
      "%+.0f kB over %.0f frames (%+.2f kB per 1000 frames); server exit code %d\n\n",
      peak_sampled_kb / 1024.0, hwm_kb / 1024.0, o.cycles, grow_kb, grow_frames, grow_per_1000,
      server_exit);

  // Ratios per cycle (same load), then their median and range.
  using Limit = std::pair<std::string, double>;
  auto smallest = [](const std::vector<Limit>& lim) {
    return *std::min_element(lim.begin(), lim.end(),
                             [](const Limit& a, const Limit& b) { return a.second < b.second; });
  };
  const Limit bind1 =
      smallest({{"dds", dds[1].fps}, {"sqlite", commit.fps}, {"tracking", tracking.fps}});
  const Limit bindn =
      smallest({{"dds", dds[3].fps}, {"sqlite", commit.fps}, {"tracking", tracking.fps}});
  auto limit_of = [&](const Cycle& cy, const std::string& name, size_t dds_index) {
    if (name == "dds") return cy.dds[dds_index].fps;
    if (name == "sqlite") return cy.commit.fps;
    if (name == "tracking") return cy.tracking.fps;
    if (name == "serial") return 1.0 / (1.0 / cy.tracking.fps + 1.0 / cy.commit.fps);
    return cy.submit.fps;  // "in-process"
  };
  // A ratio per cycle (figures taken under the same load), then the median over the cycles.
  // "wall": frames over the time from the first batch to the last ack of the configuration, the
  // BeginRun / EndRun requests between runs included; "stream": only the time a stream is open.
  json ratio_json = json::object();
  std::printf("Service throughput (window %d) / limit:   median over the cycles [min .. max]\n",
              o.window);
  std::printf(
      "                                         1 client, wall     1 client, stream   "
      "%d clients, wall   %d clients, stream\n",
      o.clients, o.clients);
  const std::vector<std::pair<std::string, const char*>> names = {
      {"dds", "dds alone (same clients, window)"},
      {"sqlite", "sqlite alone"},
      {"tracking", "tracking alone"},
      {"serial", "tracking + sqlite in series"},
      {"in-process", "SubmitBatch in process (no DDS)"}};
  auto ratio_stats = [&](const std::string& name, size_t svc, bool wall) {
    std::vector<double> v;
    for (const Cycle& cy : cycles) {
      const PhaseResult& p = cy.service[svc];
      v.push_back((wall ? p.wall_fps : p.fps) / limit_of(cy, name, svc));
    }
    return std::make_pair(Median(v), v);
  };
  auto cell = [](const std::pair<double, std::vector<double>>& r) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%5.1f%% [%2.0f..%3.0f]", 100 * r.first,
                  100 * *std::min_element(r.second.begin(), r.second.end()),
                  100 * *std::max_element(r.second.begin(), r.second.end()));
    return std::string(buf);
  };
  for (const auto& [key, label] : names) {
    const auto w1 = ratio_stats(key, 1, true), s1r = ratio_stats(key, 1, false);
    const auto wn = ratio_stats(key, 3, true), snr = ratio_stats(key, 3, false);
    std::printf("  %-34s %-18s %-18s %-18s %s\n", label, cell(w1).c_str(), cell(s1r).c_str(),
                cell(wn).c_str(), cell(snr).c_str());
    ratio_json[key] = {{"one_client",
                        {{"wall", w1.first},
                         {"stream", s1r.first},
                         {"wall_per_cycle", w1.second},
                         {"stream_per_cycle", s1r.second}}},
                       {"n_clients",
                        {{"wall", wn.first},
                         {"stream", snr.first},
                         {"wall_per_cycle", wn.second},
                         {"stream_per_cycle", snr.second}}}};
  }
  const double of_bind1 = ratio_stats(bind1.first, 1, true).first;
  const double of_bindn = ratio_stats(bindn.first, 3, true).first;
  const double of_bind1_stream = ratio_stats(bind1.first, 1, false).first;
  const double of_bindn_stream = ratio_stats(bindn.first, 3, false).first;
  std::printf(
      "  binding limit (the smallest of dds, sqlite, tracking): %s with 1 client, %s with "
      "%d\n",
      bind1.first.c_str(), bindn.first.c_str(), o.clients);
  std::printf(
      "  target >= 50 %% of the binding limit (wall):   1 client %5.1f %% %-4s   %d "
      "clients %5.1f %% %s\n",
      100 * of_bind1, of_bind1 >= 0.5 ? "met" : "MISS", o.clients, 100 * of_bindn,
      of_bindn >= 0.5 ? "met" : "MISS");
  std::printf(
      "  target >= 50 %% of the binding limit (stream): 1 client %5.1f %% %-4s   %d "
      "clients %5.1f %% %s\n",
      100 * of_bind1_stream, of_bind1_stream >= 0.5 ? "met" : "MISS", o.clients,
      100 * of_bindn_stream, of_bindn_stream >= 0.5 ? "met" : "MISS");
  // The smallest and largest batch p99 of a configuration over the cycles.
  auto p99_range = [&](size_t config) {
    std::pair<double, double> r{std::numeric_limits<double>::infinity(), 0.0};
    for (const Cycle& cy : cycles) {
      r.first = std::min(r.first, cy.service[config].latency.p99);
      r.second = std::max(r.second, cy.service[config].latency.p99);
    }
    return r;
  };
  const auto r0 = p99_range(0), r1 = p99_range(1), r2 = p99_range(2), r3 = p99_range(3);
  std::printf(
      "  target batch p99 < 10 ms, window 1:           1 client %5.2f ms %-4s  %d "
      "clients %6.2f ms %s   (per cycle %.1f .. %.1f and %.1f .. %.1f ms)\n",
      service[0].latency.p99, service[0].latency.p99 < 10 ? "met" : "MISS", o.clients,
      service[2].latency.p99, service[2].latency.p99 < 10 ? "met" : "MISS", r0.first, r0.second,
      r2.first, r2.second);
  std::printf(
      "  target batch p99 < 10 ms, window %d:           1 client %5.2f ms %-4s  %d "
      "clients %6.2f ms %s   (per cycle %.1f .. %.1f and %.1f .. %.1f ms)\n",
      o.window, s1.latency.p99, s1.latency.p99 < 10 ? "met" : "MISS", o.clients, sn.latency.p99,
      sn.latency.p99 < 10 ? "met" : "MISS", r1.first, r1.second, r3.first, r3.second);
  std::printf(
      "  (the machine's floor: tracking one batch alone has p99 %.2f ms, a commit alone "
      "p99 %.2f ms)\n",
      track_batch.per_unit.p99, commit.per_unit.p99);
  const double cpu1 = PerFrameMs(s1.peer_cpu_s, s1.frames);
  const double cpun = PerFrameMs(sn.peer_cpu_s, sn.frames);
  std::printf(
      "  server CPU per frame (EndRun included) / tracking CPU per frame: %.2f x with 1 "
      "client, %.2f x with %d\n",
      cpu1 / track_cpu, cpun / track_cpu, o.clients);
  // With --baseline-server: the new server over the baseline per cycle (same load), then the
  // median over the cycles.
  json baseline_json;
  if (baseline) {
    std::printf(
        "\nNew server / baseline server, per cycle then the median [min .. max] over the cycles\n"
        "  --server %s%s%s\n  --baseline-server %s\n",
        o.server.c_str(), o.server_store.empty() ? "" : " --store ", o.server_store.c_str(),
        o.baseline_server.c_str());
    std::printf(
        "                                   clients win  frames/s (wall)     frames/s (stream)   "
        "batch p50           batch p99           server CPU/frame\n");
    // A figure of a configuration; the ratio is new over baseline.
    const std::vector<std::pair<std::string, double (*)(const PhaseResult&)>> figures = {
        {"wall_throughput", [](const PhaseResult& p) { return p.wall_fps; }},
        {"stream_throughput", [](const PhaseResult& p) { return p.fps; }},
        {"batch_p50", [](const PhaseResult& p) { return p.latency.p50; }},
        {"batch_p99", [](const PhaseResult& p) { return p.latency.p99; }},
        {"server_cpu_per_frame",
         [](const PhaseResult& p) { return PerFrameMs(p.peer_cpu_s, p.frames); }}};
    json ratios = json::object(), baseline_service = json::object();
    for (size_t i = 0; i < 4; ++i) {
      std::vector<PhaseResult> rounds;
      for (const Cycle& cy : cycles) rounds.push_back(cy.baseline[i]);
      const PhaseResult pooled = Merge(rounds);
      baseline_service[pooled.name] = ToJson(pooled);
      std::string cols;
      json& r = ratios[pooled.name];
      for (const auto& [key, figure] : figures) {
        std::vector<double> v;
        for (const Cycle& cy : cycles) v.push_back(figure(cy.service[i]) / figure(cy.baseline[i]));
        const double median = Median(v);
        char cell[48];
        std::snprintf(cell, sizeof(cell), "  %5.3f [%4.2f..%4.2f]", median,
                      *std::min_element(v.begin(), v.end()), *std::max_element(v.begin(), v.end()));
        cols += cell;
        r[key] = {{"median", median}, {"per_cycle", v}};
      }
      std::printf("  service, %-16s %7d %3d%s\n", labels[i], pooled.clients, pooled.window,
                  cols.c_str());
    }
    std::printf(
        "  (throughput over 1: the new server is faster; latency and CPU over 1: slower. The\n"
        "   baseline runs first in odd cycles, second in even ones; baseline VmHWM %.1f MB, exit "
        "code %d)\n",
        baseline_hwm_kb / 1024.0, baseline_exit);
    baseline_json = {{"server", o.server},
                     {"baseline_server", o.baseline_server},
                     {"server_store", o.server_store},
                     {"ratios", ratios},
                     {"baseline_service", baseline_service},
                     {"baseline_vm_hwm_kb", baseline_hwm_kb},
                     {"baseline_exit", baseline_exit}};
  }
  const json machine_end = Machine();
  std::printf("  loadavg at end: %s\n", machine_end["loadavg"].get<std::string>().c_str());

  if (!o.json_path.empty()) {
    json j;
    j["machine"] = machine;
    j["machine"]["loadavg_end"] = machine_end["loadavg"];
    j["options"] = {{"data", o.data},       {"preset", o.preset},   {"batch", o.batch},
                    {"window", o.window},   {"repeat", o.repeat},   {"cycles", o.cycles},
                    {"clients", o.clients}, {"workers", o.workers}, {"domain", o.domain},
                    {"server", o.server}};
    j["payload"] = {{"sequences", payload.seqmap.size()},
                    {"frames", payload.frames},
                    {"agents", payload.agent_names.size()},
                    {"detections", payload.detections},
                    {"gt_boxes", payload.gt_boxes},
                    {"batches", payload.batches.size()},
                    {"encoded_bytes", bytes}};
    j["limits"] = {{"tracking", ToJson(tracking)},
                   {"tracking_per_batch", ToJson(track_batch)},
                   {"sqlite",
                    {{"commit", ToJson(commit)},
                     {"get_run", ToJson(get_run_stats)},
                     {"commits_over_5ms", sqlite_slow}}},
                   {"dds", json::object()}};
    for (const auto& p : dds) j["limits"]["dds"][p.name] = ToJson(p);
    j["server_work"] = {{"in_process_submit", ToJson(submit)},
                        {"in_process_end_run", ToJson(end_run)},
                        {"encode_frames", ToJson(encode)},
                        {"tracking_plus_sqlite_serial_fps", serial}};
    j["service"] = json::object();
    for (const auto& p : service) j["service"][p.name] = ToJson(p);
    j["cycles"] = json::array();
    for (const Cycle& cy : cycles) {
      j["cycles"].push_back(
          {{"tracking_fps", cy.tracking.fps},
           {"sqlite_fps", cy.commit.fps},
           {"in_process_fps", cy.submit.fps},
           {"dds_fps", {cy.dds[0].fps, cy.dds[1].fps, cy.dds[2].fps, cy.dds[3].fps}},
           {"service_fps",
            {cy.service[0].fps, cy.service[1].fps, cy.service[2].fps, cy.service[3].fps}},
           {"service_batch_p99_ms",
            {cy.service[0].latency.p99, cy.service[1].latency.p99, cy.service[2].latency.p99,
             cy.service[3].latency.p99}},
           {"loadavg", cy.loadavg}});
    }
    j["memory"] = {{"samples", memory},
                   {"peak_sampled_rss_kb", peak_sampled_kb},
                   {"vm_hwm_kb", hwm_kb},
                   {"rss_growth_kb_per_1000_frames", grow_per_1000},
                   {"server_exit", server_exit}};
    j["ratios"] = ratio_json;
    j["ratios"]["binding"] = {{"one_client", bind1.first}, {"n_clients", bindn.first}};
    j["ratios"]["of_binding"] = {{"one_client", {{"wall", of_bind1}, {"stream", of_bind1_stream}}},
                                 {"n_clients", {{"wall", of_bindn}, {"stream", of_bindn_stream}}}};
    j["targets"] = {{"half_of_binding_one_client_wall", of_bind1 >= 0.5},
                    {"half_of_binding_n_clients_wall", of_bindn >= 0.5},
                    {"half_of_binding_one_client_stream", of_bind1_stream >= 0.5},
                    {"half_of_binding_n_clients_stream", of_bindn_stream >= 0.5},
                    {"p99_ms_window_1", {service[0].latency.p99, service[2].latency.p99}},
                    {"p99_ms_window_w", {s1.latency.p99, sn.latency.p99}}};
    j["server_cpu_per_frame_over_tracking"] = {{"one_client", cpu1 / track_cpu},
                                               {"n_clients", cpun / track_cpu}};
    if (baseline) j["baseline_comparison"] = baseline_json;
    std::ofstream out(o.json_path);
    out << j.dump(2) << "\n";
    if (!out) Die("cannot write " + o.json_path);
    std::printf("  wrote %s\n", o.json_path.c_str());
  }
  std::error_code ec;
  if (!o.keep)
    fs::remove_all(tmp, ec);
  else
    std::printf("  kept %s\n", tmp.c_str());
  return 0;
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
