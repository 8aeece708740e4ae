#include "report.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <limits>

namespace cdkf::bench {

// The bytes of the payload's batches as stored input.
size_t EncodedBytes(const Payload& payload) {
  size_t bytes = 0;
  for (const auto& e : payload.encoded) {
    bytes += e.manifest.size();
    for (const auto& part : e.parts) bytes += part.data.size();
  }
  return bytes;
}

Pooled PoolCycles(const std::vector<Cycle>& cycles, const Bench& b) {
  Pooled p;
  std::vector<double> get_run;
  for (const Cycle& cy : cycles) {
    p.sqlite_slow += cy.sqlite_slow;
    get_run.insert(get_run.end(), cy.get_run_ms.begin(), cy.get_run_ms.end());
  }
  auto pool_offline = [&](OfflineResult Cycle::*m) {
    std::vector<OfflineResult> v;
    for (const Cycle& c : cycles) v.push_back(c.*m);
    return Pool(v);
  };
  p.tracking = pool_offline(&Cycle::tracking);
  p.track_batch = pool_offline(&Cycle::track_batch);
  p.submit = pool_offline(&Cycle::submit);
  p.end_run = pool_offline(&Cycle::end_run);
  p.commit = pool_offline(&Cycle::commit);
  auto pool_phase = [&](bool svc, size_t i) {
    std::vector<PhaseResult> v;
    for (const Cycle& c : cycles) v.push_back((svc ? c.service : c.dds)[i]);
    return Merge(v);
  };
  for (size_t i = 0; i < 4; ++i) {
    p.dds.push_back(pool_phase(false, i));
    p.service.push_back(pool_phase(true, i));
  }
  p.get_run = Summarize(get_run);
  p.encode = EncodeCost(b.payload, std::max(1, b.o.repeat));
  p.serial = 1.0 / (1.0 / p.tracking.fps + 1.0 / p.commit.fps);
  p.track_cpu = PerFrameMs(p.tracking.cpu_s, p.tracking.frames);
  return p;
}

// The limits (tracking, SQLite, DDS alone) and the server's own work in process.
void PrintLimits(const Bench& b, const Pooled& p) {
  const Options& o = b.o;
  std::printf(
      "Limits on the same frames, rows and batches (all cycles)  frames/s  CPU ms/frame  "
      "p50 / p99 [ms]\n");
  std::printf(
      "  tracking alone (TrackSequence, preset %s, 1 thread)   %9.0f %13.4f  %.4f / "
      "%.4f per frame\n",
      o.preset.c_str(), p.tracking.fps, p.track_cpu, p.tracking.per_unit.p50,
      p.tracking.per_unit.p99);
  std::printf(
      "  tracking alone, batch by batch (CdkfPipeline::Step)   %9.0f %13.4f  %.3f / "
      "%.3f per batch\n",
      p.track_batch.fps, PerFrameMs(p.track_batch.cpu_s, p.track_batch.frames),
      p.track_batch.per_unit.p50, p.track_batch.per_unit.p99);
  std::printf(
      "  sqlite alone (RunStore::CommitBatch of %d frames)      %9.0f %13.4f  %.3f / %.3f "
      "per commit; %d of %zu over 5 ms\n",
      o.batch, p.commit.fps, PerFrameMs(p.commit.cpu_s, p.commit.frames), p.commit.per_unit.p50,
      p.commit.per_unit.p99, p.sqlite_slow, p.commit.per_unit.n);
  std::printf(
      "  dds alone, 1 client (echo peer, window %d)             %9.0f %13.4f  see "
      "below\n",
      o.window, p.dds[1].fps, PerFrameMs(p.dds[1].peer_cpu_s, p.dds[1].frames));
  std::printf(
      "  dds alone, %d clients (echo peer, window %d)            %9.0f %13.4f  see "
      "below\n",
      o.clients, o.window, p.dds[3].fps, PerFrameMs(p.dds[3].peer_cpu_s, p.dds[3].frames));
  std::printf("The server's own work, in process (no DDS)\n");
  std::printf(
      "  TrackingService::SubmitBatch                          %9.0f %13.4f  %.3f / %.3f "
      "per batch\n",
      p.submit.fps, PerFrameMs(p.submit.cpu_s, p.submit.frames), p.submit.per_unit.p50,
      p.submit.per_unit.p99);
  std::printf(
      "  TrackingService::EndRun (evaluation, %3lld-frame run)   %9.0f %13.4f  %.2f / "
      "%.2f per run\n",
      static_cast<long long>(b.payload.frames), p.end_run.fps,
      PerFrameMs(p.end_run.cpu_s, p.end_run.frames), p.end_run.per_unit.p50,
      p.end_run.per_unit.p99);
  std::printf("  tracking + sqlite in series (computed)                %9.0f\n", p.serial);
  int64_t track_rows = 0;
  for (const auto& batch : b.rows) {
    for (const auto& f : batch) track_rows += static_cast<int64_t>(f.track_rows.size());
  }
  std::printf(
      "  (EncodeInput %.3f / %.3f ms and GetRun %.3f / %.3f ms per batch; %.1f track "
      "rows per batch)\n\n",
      p.encode.p50, p.encode.p99, p.get_run.p50, p.get_run.p99,
      static_cast<double>(track_rows) / static_cast<double>(b.payload.batches.size()));
}

// The echo and the service over DDS, and the server's stage histograms.
void PrintOverDds(const Options& o, const Pooled& p) {
  std::printf(
      "Over DDS on loopback   clients win  frames  frames/s  stream/s  lat p50  lat p99  "
      "lat max  peer CPU  client CPU\n");
  std::printf(
      "                                           (wall)                [ms]     [ms]    "
      " [ms] [ms/frame] [ms/frame]\n");
  for (size_t i = 0; i < 4; ++i) {
    PrintPhase((std::string("dds echo, ") + kConfigLabels[i]).c_str(), p.dds[i]);
  }
  for (size_t i = 0; i < 4; ++i) {
    PrintPhase((std::string("service, ") + kConfigLabels[i]).c_str(), p.service[i]);
  }
  const PhaseResult& s1 = p.service[1];
  const PhaseResult& sn = p.service[3];
  std::printf(
      "  (frames/s: wall, from the first batch to the last ack, with the BeginRun/EndRun "
      "requests between runs; stream/s: only\n   while a stream is open; latency: send -> "
      "ack of each batch. Service EndRun p50 %.1f / p99 %.1f ms with 1 client,\n   %.1f / "
      "%.1f ms with %d; BeginRun p99 %.2f ms with %d)\n\n",
      s1.end.p50, s1.end.p99, sn.end.p50, sn.end.p99, o.clients, sn.begin.p99, o.clients);
  if (p.service[0].stages.empty()) return;
  std::printf(
      "Inside the server (its status reply's stage histograms; a quantile is its bucket's bound, "
      "at most 19 %% high)\n"
      "  per batch, p50 / p99 [ms]  clients win  queue           track           commit queue    "
      "commit          server total\n");
  // A phase's histogram of `stage`, or null when the server reported none.
  auto stage_of = [](const PhaseResult& r, const char* stage) {
    auto it = r.stages.find(stage);
    return it == r.stages.end() ? nullptr : &it->second;
  };
  for (size_t i = 0; i < 4; ++i) {
    const PhaseResult& r = p.service[i];
    std::string cols;
    for (const char* stage : {"queue", "track", "commit_queue", "commit", "batch"}) {
      char cell[40];
      if (const auto* h = stage_of(r, stage)) {
        std::snprintf(cell, sizeof(cell), "  %6.3f / %6.3f", h->QuantileMs(0.5),
                      h->QuantileMs(0.99));
      } else {
        std::snprintf(cell, sizeof(cell), "  %-14s", "-");
      }
      cols += cell;
    }
    std::printf("  service, %-16s %7d %3d%s\n", kConfigLabels[i], r.clients, r.window,
                cols.c_str());
  }
  auto stage_p = [&](const PhaseResult& r, const char* stage, double q) {
    const auto* h = stage_of(r, stage);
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

// Throughput and the batch p99 of each cycle.
void PrintPerCycle(const std::vector<Cycle>& cycles) {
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
}

void PrintMemory(const Bench& b, Memory* m) {
  std::printf("Server memory                         frames  VmRSS [MB]  VmHWM [MB]\n");
  for (const json& r : b.memory) {
    std::printf("  %-32s %9lld %10.1f %11.1f\n", r["after"].get<std::string>().c_str(),
                static_cast<long long>(r["frames_processed"].get<int64_t>()),
                r["vm_rss_kb"].get<long>() / 1024.0, r["vm_hwm_kb"].get<long>() / 1024.0);
  }
  // Growth from the end of cycle 1 (allocator pools and SQLite's page cache warm) to the end.
  const json& m1 = b.memory[2];
  const json& ml = b.memory.back();
  const double grow_kb =
      static_cast<double>(ml["vm_rss_kb"].get<long>() - m1["vm_rss_kb"].get<long>());
  const double grow_frames = static_cast<double>(ml["frames_processed"].get<int64_t>() -
                                                 m1["frames_processed"].get<int64_t>());
  m->grow_per_1000 = grow_frames > 0 ? grow_kb / grow_frames * 1000 : 0.0;
  std::printf(
      "  peak sampled VmRSS %.1f MB, VmHWM %.1f MB; VmRSS from cycle 1 to cycle %d: "
      "%+.0f kB over %.0f frames (%+.2f kB per 1000 frames); server exit code %d\n\n",
      m->peak_sampled_kb / 1024.0, m->hwm_kb / 1024.0, b.o.cycles, grow_kb, grow_frames,
      m->grow_per_1000, m->server_exit);
}

Ratios PrintRatios(const Options& o, const std::vector<Cycle>& cycles, const Pooled& p) {
  using Limit = std::pair<std::string, double>;
  auto smallest = [](const std::vector<Limit>& lim) {
    return *std::min_element(lim.begin(), lim.end(),
                             [](const Limit& a, const Limit& b) { return a.second < b.second; });
  };
  Ratios r;
  r.bind1 =
      smallest({{"dds", p.dds[1].fps}, {"sqlite", p.commit.fps}, {"tracking", p.tracking.fps}})
          .first;
  r.bindn =
      smallest({{"dds", p.dds[3].fps}, {"sqlite", p.commit.fps}, {"tracking", p.tracking.fps}})
          .first;
  auto limit_of = [&](const Cycle& cy, const std::string& name, size_t dds_index) {
    if (name == "dds") return cy.dds[dds_index].fps;
    if (name == "sqlite") return cy.commit.fps;
    if (name == "tracking") return cy.tracking.fps;
    if (name == "serial") return 1.0 / (1.0 / cy.tracking.fps + 1.0 / cy.commit.fps);
    return cy.submit.fps;  // "in-process"
  };
  // "wall": frames over the time from the first batch to the last ack of the configuration, the
  // BeginRun / EndRun requests between runs included; "stream": only the time a stream is open.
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
      const PhaseResult& s = cy.service[svc];
      v.push_back((wall ? s.wall_fps : s.fps) / limit_of(cy, name, svc));
    }
    return std::make_pair(Median(v), v);
  };
  auto cell = [](const std::pair<double, std::vector<double>>& x) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%5.1f%% [%2.0f..%3.0f]", 100 * x.first,
                  100 * *std::min_element(x.second.begin(), x.second.end()),
                  100 * *std::max_element(x.second.begin(), x.second.end()));
    return std::string(buf);
  };
  for (const auto& [key, label] : names) {
    const auto w1 = ratio_stats(key, 1, true), s1r = ratio_stats(key, 1, false);
    const auto wn = ratio_stats(key, 3, true), snr = ratio_stats(key, 3, false);
    std::printf("  %-34s %-18s %-18s %-18s %s\n", label, cell(w1).c_str(), cell(s1r).c_str(),
                cell(wn).c_str(), cell(snr).c_str());
    r.table[key] = {{"one_client",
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
  r.of_bind1 = ratio_stats(r.bind1, 1, true).first;
  r.of_bindn = ratio_stats(r.bindn, 3, true).first;
  r.of_bind1_stream = ratio_stats(r.bind1, 1, false).first;
  r.of_bindn_stream = ratio_stats(r.bindn, 3, false).first;
  return r;
}

// The targets (half the binding limit, batch p99 under 10 ms) and the server's CPU per frame
// over tracking's; returns that CPU ratio with 1 and N clients.
std::pair<double, double> PrintTargets(const Options& o, const std::vector<Cycle>& cycles,
                                       const Pooled& p, const Ratios& r) {
  const PhaseResult& s1 = p.service[1];
  const PhaseResult& sn = p.service[3];
  std::printf(
      "  binding limit (the smallest of dds, sqlite, tracking): %s with 1 client, %s with "
      "%d\n",
      r.bind1.c_str(), r.bindn.c_str(), o.clients);
  std::printf(
      "  target >= 50 %% of the binding limit (wall):   1 client %5.1f %% %-4s   %d "
      "clients %5.1f %% %s\n",
      100 * r.of_bind1, r.of_bind1 >= 0.5 ? "met" : "MISS", o.clients, 100 * r.of_bindn,
      r.of_bindn >= 0.5 ? "met" : "MISS");
  std::printf(
      "  target >= 50 %% of the binding limit (stream): 1 client %5.1f %% %-4s   %d "
      "clients %5.1f %% %s\n",
      100 * r.of_bind1_stream, r.of_bind1_stream >= 0.5 ? "met" : "MISS", o.clients,
      100 * r.of_bindn_stream, r.of_bindn_stream >= 0.5 ? "met" : "MISS");
  // The smallest and largest batch p99 of a configuration over the cycles.
  auto p99_range = [&](size_t config) {
    std::pair<double, double> x{std::numeric_limits<double>::infinity(), 0.0};
    for (const Cycle& cy : cycles) {
      x.first = std::min(x.first, cy.service[config].latency.p99);
      x.second = std::max(x.second, cy.service[config].latency.p99);
    }
    return x;
  };
  const auto r0 = p99_range(0), r1 = p99_range(1), r2 = p99_range(2), r3 = p99_range(3);
  std::printf(
      "  target batch p99 < 10 ms, window 1:           1 client %5.2f ms %-4s  %d "
      "clients %6.2f ms %s   (per cycle %.1f .. %.1f and %.1f .. %.1f ms)\n",
      p.service[0].latency.p99, p.service[0].latency.p99 < 10 ? "met" : "MISS", o.clients,
      p.service[2].latency.p99, p.service[2].latency.p99 < 10 ? "met" : "MISS", r0.first, r0.second,
      r2.first, r2.second);
  std::printf(
      "  target batch p99 < 10 ms, window %d:           1 client %5.2f ms %-4s  %d "
      "clients %6.2f ms %s   (per cycle %.1f .. %.1f and %.1f .. %.1f ms)\n",
      o.window, s1.latency.p99, s1.latency.p99 < 10 ? "met" : "MISS", o.clients, sn.latency.p99,
      sn.latency.p99 < 10 ? "met" : "MISS", r1.first, r1.second, r3.first, r3.second);
  std::printf(
      "  (the machine's floor: tracking one batch alone has p99 %.2f ms, a commit alone "
      "p99 %.2f ms)\n",
      p.track_batch.per_unit.p99, p.commit.per_unit.p99);
  const double cpu1 = PerFrameMs(s1.peer_cpu_s, s1.frames) / p.track_cpu;
  const double cpun = PerFrameMs(sn.peer_cpu_s, sn.frames) / p.track_cpu;
  std::printf(
      "  server CPU per frame (EndRun included) / tracking CPU per frame: %.2f x with 1 "
      "client, %.2f x with %d\n",
      cpu1, cpun, o.clients);
  return {cpu1, cpun};
}

// With --baseline-server: the new server over the baseline per cycle (same load), then the
// median over the cycles; their JSON.
json PrintBaselineComparison(const Options& o, const std::vector<Cycle>& cycles,
                             long baseline_hwm_kb, int baseline_exit) {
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
    std::printf("  service, %-16s %7d %3d%s\n", kConfigLabels[i], pooled.clients, pooled.window,
                cols.c_str());
  }
  std::printf(
      "  (throughput over 1: the new server is faster; latency and CPU over 1: slower. The\n"
      "   baseline runs first in odd cycles, second in even ones; baseline VmHWM %.1f MB, exit "
      "code %d)\n",
      baseline_hwm_kb / 1024.0, baseline_exit);
  return {{"server", o.server},
          {"baseline_server", o.baseline_server},
          {"server_store", o.server_store},
          {"ratios", ratios},
          {"baseline_service", baseline_service},
          {"baseline_vm_hwm_kb", baseline_hwm_kb},
          {"baseline_exit", baseline_exit}};
}

void WriteJson(const Bench& b, const Report& r) {
  const Options& o = b.o;
  const Payload& payload = b.payload;
  const Pooled& p = r.pooled;
  json j;
  j["machine"] = r.machine;
  j["machine"]["loadavg_end"] = r.machine_end["loadavg"];
  j["options"] = {{"data", o.data},       {"preset", o.preset},   {"batch", o.batch},
                  {"window", o.window},   {"repeat", o.repeat},   {"cycles", o.cycles},
                  {"clients", o.clients}, {"workers", o.workers}, {"domain", o.domain},
                  {"server", o.server}};
  j["payload"] = {{"sequences", payload.seqmap.size()},    {"frames", payload.frames},
                  {"agents", payload.agent_names.size()},  {"detections", payload.detections},
                  {"gt_boxes", payload.gt_boxes},          {"batches", payload.batches.size()},
                  {"encoded_bytes", EncodedBytes(payload)}};
  j["limits"] = {{"tracking", ToJson(p.tracking)},
                 {"tracking_per_batch", ToJson(p.track_batch)},
                 {"sqlite",
                  {{"commit", ToJson(p.commit)},
                   {"get_run", ToJson(p.get_run)},
                   {"commits_over_5ms", p.sqlite_slow}}},
                 {"dds", json::object()}};
  for (const auto& d : p.dds) j["limits"]["dds"][d.name] = ToJson(d);
  j["server_work"] = {{"in_process_submit", ToJson(p.submit)},
                      {"in_process_end_run", ToJson(p.end_run)},
                      {"encode_frames", ToJson(p.encode)},
                      {"tracking_plus_sqlite_serial_fps", p.serial}};
  j["service"] = json::object();
  for (const auto& s : p.service) j["service"][s.name] = ToJson(s);
  j["cycles"] = json::array();
  for (const Cycle& cy : r.cycles) {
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
  j["memory"] = {{"samples", b.memory},
                 {"peak_sampled_rss_kb", r.memory.peak_sampled_kb},
                 {"vm_hwm_kb", r.memory.hwm_kb},
                 {"rss_growth_kb_per_1000_frames", r.memory.grow_per_1000},
                 {"server_exit", r.memory.server_exit}};
  const Ratios& x = r.ratios;
  j["ratios"] = x.table;
  j["ratios"]["binding"] = {{"one_client", x.bind1}, {"n_clients", x.bindn}};
  j["ratios"]["of_binding"] = {
      {"one_client", {{"wall", x.of_bind1}, {"stream", x.of_bind1_stream}}},
      {"n_clients", {{"wall", x.of_bindn}, {"stream", x.of_bindn_stream}}}};
  const PhaseResult& s1 = p.service[1];
  const PhaseResult& sn = p.service[3];
  j["targets"] = {{"half_of_binding_one_client_wall", x.of_bind1 >= 0.5},
                  {"half_of_binding_n_clients_wall", x.of_bindn >= 0.5},
                  {"half_of_binding_one_client_stream", x.of_bind1_stream >= 0.5},
                  {"half_of_binding_n_clients_stream", x.of_bindn_stream >= 0.5},
                  {"p99_ms_window_1", {p.service[0].latency.p99, p.service[2].latency.p99}},
                  {"p99_ms_window_w", {s1.latency.p99, sn.latency.p99}}};
  j["server_cpu_per_frame_over_tracking"] = {{"one_client", r.cpu_over_tracking.first},
                                             {"n_clients", r.cpu_over_tracking.second}};
  if (!r.baseline.is_null()) j["baseline_comparison"] = r.baseline;
  std::ofstream out(o.json_path);
  out << j.dump(2) << "\n";
  if (!out) Die("cannot write " + o.json_path);
  std::printf("  wrote %s\n", o.json_path.c_str());
}

}  // namespace cdkf::bench
