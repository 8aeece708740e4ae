// Load on the real cdkf-server process over loopback: 8 clients submit 32 synthetic sequences
// in all (4 each, two presets) at once while a ninth keeps querying. Every frame is committed
// exactly once, every run's evaluation equals the offline `cdkf track` + `cdkf eval` of the same
// sequences, queries keep answering, and the server's resident memory is sampled throughout.
// Latency and memory are printed, not asserted (speed is for benchmarks), except that memory must
// not keep growing from round to round in the soak variant.
//
// Soak: CDKF_SOAK_ROUNDS=N repeats the whole load N times against one server (default 1).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cdkf/support/proc.h"
#include "cdkf/support/process.h"
#include "commands.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using support::ChildProcess;
using support::ProcStatusKb;
using support::ReadFile;
using testing::BinPath;

int Cdkf(const testing::TempDir& tmp, const std::vector<std::string>& args, std::string* out) {
  static std::atomic<int> n{0};
  const std::string o = tmp.File("cdkf-" + std::to_string(++n) + ".out");
  ChildProcess p(BinPath("cdkf"), args, o, o + ".err");
  const int rc = p.Wait(300s);
  if (out) *out = ReadFile(o);
  EXPECT_EQ(rc, 0) << ReadFile(o + ".err");
  return rc;
}

TEST(ServerLoadTest, EightClientsSubmit32SequencesWhileQueriesRun) {
  constexpr int kClients = 8, kSequences = 32, kFrames = 40;
  const char* rounds_env = std::getenv("CDKF_SOAK_ROUNDS");
  const int rounds = rounds_env != nullptr ? std::max(1, std::atoi(rounds_env)) : 1;
  testing::TempDir tmp;
  const std::string data = tmp.File("sim");
  ASSERT_EQ(Cdkf(tmp,
                 {"simulate", "--out", data, "--sequences", std::to_string(kSequences), "--frames",
                  std::to_string(kFrames), "--agents", "2", "--seed", "11"},
                 nullptr),
            0);
  // Client k submits sequences 4k .. 4k+3 (its own seqmap).
  std::vector<std::string> seqmaps, seqmap_lines;
  {
    std::ifstream in(data + "/seqmap.txt");
    for (std::string l; std::getline(in, l);)
      if (!l.empty()) seqmap_lines.push_back(l);
  }
  ASSERT_EQ(seqmap_lines.size(), static_cast<size_t>(kSequences));
  for (int k = 0; k < kClients; ++k) {
    seqmaps.push_back(tmp.File("seqmap-" + std::to_string(k) + ".txt"));
    std::ofstream out(seqmaps.back());
    for (int q = 0; q < kSequences / kClients; ++q) out << seqmap_lines[k * 4 + q] << "\n";
  }
  auto preset = [](int k) { return k % 2 ? "cdkf" : "ab3dmot"; };
  const std::vector<std::string> det = {"--det", "ego=" + data + "/detection/ego", "--det",
                                        "1=" + data + "/detection/1"};
  // Offline results of each client's sequences.
  std::vector<json> offline(kClients);
  for (int k = 0; k < kClients; ++k) {
    const std::string results = tmp.File("offline-" + std::to_string(k));
    std::vector<std::string> track = {"track",    "--preset", preset(k), "--seqmap",
                                      seqmaps[k], "--out",    results};
    track.insert(track.end(), det.begin(), det.end());
    ASSERT_EQ(Cdkf(tmp, track, nullptr), 0);
    std::string out;
    ASSERT_EQ(Cdkf(tmp,
                   {"eval", "--labels", data + "/label", "--seqmap", seqmaps[k], "--results",
                    results, "--protocol", "3d", "--json"},
                   &out),
              0);
    offline[k] = json::parse(out)["metrics"];
  }

  const std::string partition = "cdkf-load-" + std::to_string(::getpid());
  ChildProcess server(BinPath("cdkf-server"),
                      {"--db", tmp.File("cdkf.sqlite"), "--partition", partition, "--workers", "2"},
                      "", tmp.File("server.log"));
  std::vector<long> rss_after_round;
  long rss_start = -1;
  for (int round = 0; round < rounds; ++round) {
    std::vector<int> rc(kClients, -1);
    std::vector<std::string> outs(kClients), errs(kClients);
    std::atomic<bool> done{false};
    std::vector<double> latency_ms;
    long rss_peak_sampled = 0;
    std::thread querier([&] {
      while (!done) {
        ServiceArgs q;
        q.partition = partition;
        q.json = true;
        q.timeout_ms = 8000;
        std::ostringstream o, e;
        const auto t0 = std::chrono::steady_clock::now();
        if (RunRuns(q, o, e) == 0) {
          latency_ms.push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                  .count());
        }
        rss_peak_sampled = std::max(rss_peak_sampled, ProcStatusKb(server.pid(), "VmRSS"));
        if (rss_start < 0) rss_start = ProcStatusKb(server.pid(), "VmRSS");
        std::this_thread::sleep_for(20ms);
      }
    });
    std::vector<std::thread> clients;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < kClients; ++k) {
      clients.emplace_back([&, k] {
        ServiceArgs a;
        a.partition = partition;
        a.timeout_ms = 15000;
        a.json = true;
        a.det = {det[1], det[3]};
        a.labels = data + "/label";
        a.seqmap = seqmaps[k];
        a.preset = preset(k);
        a.name = "load-r" + std::to_string(round) + "-c" + std::to_string(k);
        a.batch_frames = 8;
        a.window = 4;
        std::ostringstream o, e;
        rc[k] = RunSubmit(a, o, e);
        outs[k] = o.str();
        errs[k] = e.str();
      });
    }
    for (auto& t : clients) t.join();
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    done = true;
    querier.join();
    for (int k = 0; k < kClients; ++k) {
      ASSERT_EQ(rc[k], 0) << "client " << k << ": " << errs[k];
      const json result = json::parse(outs[k]);
      EXPECT_EQ(result["run"]["frames"], kFrames * kSequences / kClients) << "client " << k;
      const json& served = result["evaluation"]["overall"]["3d"];
      for (const char* key :
           {"samota", "amota", "amotp", "mota", "motp", "ids", "frag", "tp", "fp", "fn"})
        EXPECT_EQ(served[key], offline[k][key]) << "client " << k << " " << key;
    }
    std::sort(latency_ms.begin(), latency_ms.end());
    ASSERT_FALSE(latency_ms.empty()) << "queries answered during the load";
    rss_after_round.push_back(ProcStatusKb(server.pid(), "VmRSS"));
    std::printf(
        "round %d: %d clients, %d sequences, %d frames in %.2f s (%.0f frames/s); %zu queries, "
        "latency p50 %.1f ms, p90 %.1f ms, max %.1f ms; server RSS %ld kB after the round, "
        "sampled peak %ld kB, VmHWM %ld kB\n",
        round, kClients, kSequences, kSequences * kFrames, wall, kSequences * kFrames / wall,
        latency_ms.size(), latency_ms[latency_ms.size() / 2],
        latency_ms[latency_ms.size() * 9 / 10], latency_ms.back(), rss_after_round.back(),
        rss_peak_sampled, ProcStatusKb(server.pid(), "VmHWM"));
  }
  // Every frame of every run is in the database once.
  std::string out;
  ASSERT_EQ(Cdkf(tmp, {"runs", "--json", "--partition", partition}, &out), 0);
  const json runs = json::parse(out)["runs"];
  ASSERT_EQ(runs.size(), static_cast<size_t>(kClients * rounds));
  for (const json& r : runs) {
    EXPECT_EQ(r["status"], "complete");
    EXPECT_EQ(r["frames"], kFrames * kSequences / kClients);
  }
  std::printf("server RSS at the start %ld kB, peak (VmHWM) %ld kB over %d rounds\n", rss_start,
              ProcStatusKb(server.pid(), "VmHWM"), rounds);
  if (rounds >= 3) {
    // Bounded: after the first rounds warm the allocator, memory stops growing with the frames.
    EXPECT_LE(rss_after_round.back(), rss_after_round[1] + rss_after_round[1] / 5 + 8 * 1024)
        << "server memory keeps growing: " << rss_after_round[1] << " kB after round 1, "
        << rss_after_round.back() << " kB after round " << rounds - 1;
  }
  EXPECT_EQ(server.Signal(SIGTERM), 0);
}

}  // namespace
}  // namespace cdkf::client
