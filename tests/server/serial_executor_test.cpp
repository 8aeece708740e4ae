// SerialExecutor: a key's jobs run one at a time in order, keys run in parallel, Shutdown runs
// what was queued.
#include "cdkf/server/serial_executor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

namespace cdkf::server {
namespace {

TEST(SerialExecutorTest, AKeysJobsRunInOrderOneAtATime) {
  SerialExecutor ex(4, "test");
  std::mutex mu;
  std::vector<std::vector<int>> order(3);
  std::atomic<int> running[3] = {0, 0, 0};
  std::atomic<bool> overlapped{false};
  for (int i = 0; i < 200; ++i)
    for (int key = 0; key < 3; ++key) {
      ASSERT_TRUE(ex.Submit(key, [&, key, i] {
        if (running[key].fetch_add(1) != 0) overlapped = true;
        std::this_thread::sleep_for(std::chrono::microseconds(50));
        {
          std::lock_guard<std::mutex> l(mu);
          order[key].push_back(i);
        }
        running[key].fetch_sub(1);
      }));
    }
  ex.Shutdown();
  EXPECT_FALSE(overlapped) << "two jobs of one key ran at once";
  for (int key = 0; key < 3; ++key) {
    ASSERT_EQ(order[key].size(), 200u);
    for (int i = 0; i < 200; ++i) EXPECT_EQ(order[key][i], i) << "key " << key;
  }
}

TEST(SerialExecutorTest, ASlowKeyDoesNotHoldUpTheOthers) {
  SerialExecutor ex(2, "test");
  std::atomic<bool> release{false}, other_done{false};
  ex.Submit(1, [&] {
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  ex.Submit(1, [] {});  // queued behind the slow one
  ex.Submit(2, [&] { other_done = true; });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!other_done && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(other_done) << "key 2 waited for key 1";
  release = true;
}

// Issue 29, item 4: two large runs' evaluations held both evaluation threads for 75 s and a
// small run's EndRun waited behind them. Heavy jobs take at most `max_heavy` threads; a light job
// runs at once while heavy ones wait for their thread.
TEST(SerialExecutorTest, HeavyJobsLeaveAThreadToLightOnes) {
  SerialExecutor ex(2, "test", /*max_heavy=*/1);
  std::atomic<bool> release{false}, light_done{false};
  std::atomic<int> heavy_running{0}, heavy_peak{0}, heavy_done{0};
  for (int key = 1; key <= 3; ++key) {
    ex.Submit(
        key,
        [&] {
          const int now = ++heavy_running;
          heavy_peak = std::max(heavy_peak.load(), now);
          while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
          --heavy_running;
          ++heavy_done;
        },
        SerialExecutor::Weight::kHeavy);
  }
  ex.Submit(9, [&] { light_done = true; });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!light_done && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(light_done) << "the light job waited behind heavy ones";
  EXPECT_EQ(heavy_peak.load(), 1) << "heavy jobs took more than their threads";
  release = true;
  ex.Shutdown();
  EXPECT_EQ(heavy_done.load(), 3) << "a heavy job queued at the limit was not run";
}

TEST(SerialExecutorTest, ShutdownRunsWhatWasQueuedAndRefusesMore) {
  std::atomic<int> done{0};
  SerialExecutor ex(1, "test");
  for (int i = 0; i < 50; ++i) ex.Submit(i % 5, [&] { ++done; });
  ex.Shutdown();
  EXPECT_EQ(done, 50);
  EXPECT_FALSE(ex.Submit(1, [&] { ++done; }));
  ex.Shutdown();  // idempotent
  EXPECT_EQ(done, 50);
}

TEST(SerialExecutorTest, AJobMaySubmitTheNextOfItsKey) {
  std::atomic<int> done{0};
  SerialExecutor ex(2, "test");
  std::function<void(int)> chain = [&](int n) {
    ++done;
    if (n > 0) ex.Submit(7, [&chain, n] { chain(n - 1); });
  };
  ex.Submit(7, [&] { chain(9); });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (done < 10 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ex.Shutdown();
  EXPECT_EQ(done, 10);
}

}  // namespace
}  // namespace cdkf::server
