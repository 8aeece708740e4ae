// The tables and the JSON of cdkf_service_bench (main.cpp runs the phases, this prints what they
// measured): every figure pooled over the cycles, the limits, the service over DDS and inside
// the server, per cycle, the server's memory, the throughput over each limit, the targets and
// the comparison with --baseline-server.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "phases.h"
#include "stats.h"

namespace cdkf::bench {

// The service configurations of a cycle, in order (1 client and N, window 1 and W).
inline constexpr const char* kConfigLabels[] = {"round trip", "throughput", "round trip",
                                                "throughput"};

// Every figure pooled over the cycles.
struct Pooled {
  OfflineResult tracking, track_batch, submit, end_run, commit;
  std::vector<PhaseResult> dds, service;  // 1c-w1, 1c-wW, Nc-w1, Nc-wW
  int sqlite_slow = 0;                    // commits over 5 ms
  Stats get_run;                          // [ms] RunStore::GetRun after each commit
  Stats encode;                           // [ms] EncodeInput per batch
  double serial = 0;                      // [frames/s] tracking + sqlite in series
  double track_cpu = 0;                   // [ms/frame] tracking alone
};

// The server's memory after the warm-up and each cycle, and how it ended.
struct Memory {
  long peak_sampled_kb = 0;  // [kB] the largest VmRSS sampled during the cycles
  long hwm_kb = 0;           // [kB] VmHWM after the cycles
  int server_exit = 0;       // --server's exit code after SIGTERM
  double grow_per_1000 = 0;  // [kB per 1000 frames] VmRSS from the end of cycle 1 to the end
};

// The service's throughput over each limit, a ratio per cycle (same load) then their median.
struct Ratios {
  json table = json::object();  // per limit: 1 and N clients, wall and stream
  std::string bind1, bindn;     // the binding limit with 1 and N clients
  double of_bind1 = 0, of_bindn = 0, of_bind1_stream = 0, of_bindn_stream = 0;
};

// Everything one run measured, for --json.
struct Report {
  json machine, machine_end;
  std::vector<Cycle> cycles;
  Pooled pooled;
  Memory memory;
  Ratios ratios;
  std::pair<double, double> cpu_over_tracking;  // 1 and N clients
  json baseline;                                // null without --baseline-server
};

// The bytes of the payload's batches as stored input.
size_t EncodedBytes(const Payload& payload);

// The cycles' figures pooled; EncodeInput measured here on the payload (--repeat passes).
Pooled PoolCycles(const std::vector<Cycle>& cycles, const Bench& b);

// The limits (tracking, SQLite, DDS alone) and the server's own work in process.
void PrintLimits(const Bench& b, const Pooled& p);

// The echo and the service over DDS, and the server's stage histograms.
void PrintOverDds(const Options& o, const Pooled& p);

// Throughput and the batch p99 of each cycle.
void PrintPerCycle(const std::vector<Cycle>& cycles);

// The server's memory after the warm-up and each cycle (Bench::memory), with the growth from the
// end of cycle 1 to the end, which it sets in m->grow_per_1000.
void PrintMemory(const Bench& b, Memory* m);

// The service's throughput (window W) over each limit with 1 and N clients, wall and stream, and
// over the binding one (the smallest of dds, sqlite and tracking).
Ratios PrintRatios(const Options& o, const std::vector<Cycle>& cycles, const Pooled& p);

// The targets (half the binding limit, batch p99 under 10 ms) and the server's CPU per frame
// over tracking's; returns that CPU ratio with 1 and N clients.
std::pair<double, double> PrintTargets(const Options& o, const std::vector<Cycle>& cycles,
                                       const Pooled& p, const Ratios& r);

// With --baseline-server: the new server over the baseline per cycle (same load), then the
// median over the cycles; their JSON.
json PrintBaselineComparison(const Options& o, const std::vector<Cycle>& cycles,
                             long baseline_hwm_kb, int baseline_exit);

// Writes every figure as JSON to --json (exits naming the file when it cannot).
void WriteJson(const Bench& b, const Report& r);

}  // namespace cdkf::bench
