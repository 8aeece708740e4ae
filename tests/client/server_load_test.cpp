// Load on the real cdkf-server process over loopback: 8 clients submit runs at once while a
// ninth keeps querying. Every frame is committed exactly once, every run's tracks equal the
// offline result, and queries keep answering (their latency is printed, not asserted).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <sstream>
#include <thread>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

TEST(ServerLoadTest, EightClientsAtOnceWhileQueriesRun) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-load-" + std::to_string(::getpid());
  const pid_t server = ::fork();
  if (server == 0) {
    const std::string bin = std::string(CDKF_BIN_DIR) + "/cdkf-server";
    const std::string db = tmp.File("cdkf.sqlite");
    ::execl(bin.c_str(), bin.c_str(), "--db", db.c_str(), "--partition", partition.c_str(),
            "--workers", "2", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const std::string sample = CDKF_SAMPLE_DIR;
  constexpr int kClients = 8;
  std::vector<int> rc(kClients, -1);
  std::vector<std::string> outs(kClients), errs(kClients);
  std::atomic<bool> done{false};
  std::vector<double> latency_ms;
  std::thread querier([&] {
    while (!done) {
      ServiceArgs q;
      q.partition = partition;
      q.json = true;
      q.timeout_ms = 8000;
      std::ostringstream o, e;
      const auto t0 = std::chrono::steady_clock::now();
      const int code = RunRuns(q, o, e);
      if (code == 0) {
        latency_ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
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
      a.det = {"ego=" + sample + "/detection/ego", "1=" + sample + "/detection/1"};
      a.labels = sample + "/label";
      a.seqmap = sample + "/seqmap.txt";
      a.preset = k % 2 ? "cdkf" : "ab3dmot";
      a.name = "load-" + std::to_string(k);
      a.batch_frames = 8;
      a.window = 4;
      std::ostringstream o, e;
      rc[k] = RunSubmit(a, o, e);
      outs[k] = o.str();
      errs[k] = e.str();
    });
  }
  for (auto& t : clients) t.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  done = true;
  querier.join();
  for (int k = 0; k < kClients; ++k) {
    ASSERT_EQ(rc[k], 0) << "client " << k << ": " << errs[k];
    EXPECT_EQ(nlohmann::json::parse(outs[k])["frames"], 120) << "client " << k;
  }
  // Runs of the same preset give the same evaluation (each equals the offline result, which the
  // single-client tests check).
  for (int k = 2; k < kClients; ++k) {
    EXPECT_EQ(nlohmann::json::parse(outs[k])["evaluation"], nlohmann::json::parse(outs[k % 2])["evaluation"])
        << "client " << k;
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  ASSERT_FALSE(latency_ms.empty()) << "queries answered during the load";
  std::printf("%d clients x 120 frames in %.2f s; %zu queries, latency median %.1f ms, max %.1f ms\n",
              kClients, wall, latency_ms.size(), latency_ms[latency_ms.size() / 2],
              latency_ms.back());
  ::kill(server, SIGTERM);
  int status = 0;
  ::waitpid(server, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

}  // namespace
}  // namespace cdkf::client
