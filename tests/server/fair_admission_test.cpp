// Issue 29, items 3 and 8: the run slots cannot be held by a flood. The fairness rule at the
// limit of runs in progress, the deadline of a run that never takes a batch, the token bucket of
// BeginRuns, and the reason the owner of a run the server ended is told.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/server/tracking_service.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "rate_limiter.h"
#include "run_registry.h"
#include "server/submit_frames.h"
#include "test_env.h"

namespace cdkf::server {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

HeldRun Held(int64_t run, const std::string& client, double idle_s, bool took_batch,
             bool busy = false) {
  HeldRun h;
  h.run = run;
  h.client = client;
  h.idle_s = idle_s;
  h.took_batch = took_batch;
  h.busy = busy;
  return h;
}

TEST(ChooseEvictionTest, TheBiggestHolderGivesUpItsLongestIdleBatchlessRun) {
  // Client a holds 3 (one batchless), b holds 2, the asker c holds none.
  const std::vector<HeldRun> runs = {Held(1, "a", 50, true), Held(2, "a", 3, false),
                                     Held(3, "a", 1, true), Held(4, "b", 90, false),
                                     Held(5, "b", 80, false)};
  std::optional<size_t> v = ChooseEviction(runs, "c", 10);
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(runs[*v].run, 2) << "a holds the most; of its runs the batchless one";
  // Without a's batchless run, a's run idle for 50 s.
  std::vector<HeldRun> no_batchless = runs;
  no_batchless.erase(no_batchless.begin() + 1);
  no_batchless.push_back(Held(6, "a", 0, true));
  v = ChooseEviction(no_batchless, "c", 10);
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(no_batchless[*v].run, 1);
}

TEST(ChooseEvictionTest, ActiveBusyAndFairlySharedRunsAreKept) {
  // Runs in use (batches, idle below the threshold) and busy ones are never given up.
  EXPECT_FALSE(ChooseEviction(
      {Held(1, "a", 2, true), Held(2, "a", 0, false, true), Held(3, "a", 1, true)}, "c", 10));
  // The asker holds 1, the biggest holder 2: no gain in fairness, nothing given up.
  EXPECT_FALSE(ChooseEviction(
      {Held(1, "a", 99, false), Held(2, "a", 99, false), Held(3, "c", 0, true)}, "c", 10));
  // In process ("") neither asks for fairness nor loses runs to it.
  EXPECT_FALSE(ChooseEviction({Held(1, "a", 99, false), Held(2, "a", 99, false)}, "", 10));
  EXPECT_FALSE(ChooseEviction({Held(1, "", 99, false), Held(2, "", 99, false)}, "c", 10));
  // A client with one run never loses it, however idle.
  EXPECT_FALSE(ChooseEviction({Held(1, "a", 999, false), Held(2, "b", 999, false)}, "c", 10));
}

TEST(TokenBucketTest, ABurstThenTheRateAndTheWaitUntilTheNextToken) {
  const Clock::time_point t0{};
  TokenBucket b(2.0, 3, t0);  // 2 a second, 3 at once
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(b.Take(t0).has_value()) << i;
  std::optional<Clock::duration> wait = b.Take(t0);
  ASSERT_TRUE(wait.has_value());
  EXPECT_NEAR(std::chrono::duration<double>(*wait).count(), 0.5, 1e-6);
  EXPECT_TRUE(b.Take(t0 + milliseconds(400)).has_value()) << "not yet";
  EXPECT_FALSE(b.Take(t0 + milliseconds(500)).has_value());
  EXPECT_FALSE(b.Full(t0 + milliseconds(1900)));
  EXPECT_TRUE(b.Full(t0 + milliseconds(2000)));
  // Never more than the burst, however long it waited.
  const Clock::time_point later = t0 + std::chrono::hours(1);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(b.Take(later).has_value()) << i;
  EXPECT_TRUE(b.Take(later).has_value());
}

TEST(RateLimiterTest, EachKeyHasItsOwnBucketAndFullBucketsAreForgotten) {
  const Clock::time_point t0{};
  RateLimiter limiter(60, 2, /*max_keys=*/2);  // one a second
  EXPECT_FALSE(limiter.Take("a", t0));
  EXPECT_FALSE(limiter.Take("a", t0));
  EXPECT_TRUE(limiter.Take("a", t0)) << "a's burst is spent";
  EXPECT_FALSE(limiter.Take("b", t0)) << "b is not held up by a";
  // At max_keys, a refilled bucket is forgotten: "a" is back to a full bucket either way.
  EXPECT_FALSE(limiter.Take("c", t0 + std::chrono::seconds(5)));
  EXPECT_FALSE(limiter.Take("a", t0 + std::chrono::seconds(5)));
  RateLimiter none(0, 1);
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(none.Take("a", t0)) << "0 a minute: no limit";
}

TrackingService MakeService(const testing::TempDir& tmp, const ServiceLimits& limits) {
  Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(tmp.File("cdkf.sqlite"));
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  return TrackingService(std::make_unique<storage::SqliteRunStore>(std::move(*store)), "test",
                         limits);
}

Caller Client(const std::string& guid) {
  Caller c;
  c.client_id = guid;
  return c;
}

RunSpec Spec(const std::string& name) {
  RunSpec spec;
  spec.name = name;
  spec.preset = "ab3dmot";
  return spec;
}

std::vector<FrameInput> OneFrame(int frame) {
  FrameInput f;
  f.sequence = "0000";
  f.frame = frame;
  f.agents.resize(1);
  f.agents[0].detections.push_back({Box3D{10, -1, 5, 4, 1.8, 1.5, 0}, 0.9, 2});
  return {f};
}

// Issue 29, item 3: eight clients holding every slot kept everyone else out for 600 s.
TEST(FairAdmissionTest, AtTheLimitAClientHoldingFewerRunsEvictsAnIdleRunOfTheBiggestHolder) {
  testing::TempDir tmp;
  ServiceLimits limits;
  limits.max_runs_in_flight = 4;
  limits.max_runs_per_client = 3;
  TrackingService svc = MakeService(tmp, limits);
  const Caller hog = Client("hog"), other = Client("other"), late = Client("late");
  std::vector<int64_t> hogs;
  for (int i = 0; i < 3; ++i) hogs.push_back(svc.BeginRun(Spec("hog"), hog)->run);
  // The hog streams into its first run: not evictable while in use.
  ASSERT_TRUE(SubmitFrames(svc, hogs[0], 0, OneFrame(0), hog).ok());
  const int64_t mine = svc.BeginRun(Spec("other"), other)->run;
  ASSERT_EQ(svc.ActiveRuns().size(), 4u);

  Result<BegunRun> got = svc.BeginRun(Spec("late"), late);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(svc.ActiveRuns().size(), 4u);
  EXPECT_FALSE(svc.HoldsRun(hogs[1]) && svc.HoldsRun(hogs[2])) << "no hog run was evicted";
  EXPECT_TRUE(svc.HoldsRun(hogs[0])) << "the run in use was evicted";
  EXPECT_TRUE(svc.HoldsRun(mine));
  const int64_t evicted = svc.HoldsRun(hogs[1]) ? hogs[2] : hogs[1];
  EXPECT_EQ(svc.GetRun(evicted)->status, storage::RunStatus::kFailed);
  EXPECT_NE(svc.GetEvaluation(evicted)->find("evicted"), std::string::npos)
      << *svc.GetEvaluation(evicted);
  // Its owner's next batch is told why.
  Result<BatchAck> late_batch = SubmitFrames(svc, evicted, 0, OneFrame(0), hog);
  ASSERT_FALSE(late_batch.ok());
  EXPECT_NE(late_batch.status().message().find("evicted: the server was at its limit of 4 runs"),
            std::string::npos)
      << late_batch.status().message();

  // Shares are now 2, 1, 1: the hog may not take a slot back, nor may `other` take a second
  // one (it would evict from a holder only one ahead of it).
  Result<BegunRun> back = svc.BeginRun(Spec("hog again"), hog);
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.status().message().find("4 runs are in progress, the limit is 4"),
            std::string::npos)
      << back.status().message();
  EXPECT_FALSE(svc.BeginRun(Spec("other 2"), other).ok());
  // In process: the limit without fairness.
  EXPECT_FALSE(svc.BeginRun(Spec("local")).ok());
}

TEST(FairAdmissionTest, ARunWithoutAFirstBatchIsAbandonedAfterItsDeadline) {
  testing::TempDir tmp;
  ServiceLimits limits;
  limits.first_batch_within = std::chrono::seconds(1);
  TrackingService svc = MakeService(tmp, limits);
  const Caller c = Client("c");
  const int64_t batchless = svc.BeginRun(Spec("squat"), c)->run;
  const int64_t streaming = svc.BeginRun(Spec("stream"), c)->run;
  ASSERT_TRUE(SubmitFrames(svc, streaming, 0, OneFrame(0), c).ok());
  EXPECT_TRUE(svc.AbandonIdleRuns(std::chrono::seconds(600)).empty()) << "before the deadline";
  std::this_thread::sleep_for(milliseconds(1100));
  EXPECT_EQ(svc.AbandonIdleRuns(std::chrono::seconds(600)), std::vector<int64_t>{batchless});
  EXPECT_TRUE(svc.HoldsRun(streaming)) << "a run that took a batch has the idle limit";
  EXPECT_NE(svc.GetEvaluation(batchless)->find("no first batch within"), std::string::npos)
      << *svc.GetEvaluation(batchless);
  Result<BatchAck> b = SubmitFrames(svc, batchless, 0, OneFrame(0), c);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("the server ended it: abandoned: no first batch"),
            std::string::npos)
      << b.status().message();
}

// Issue 29, item 8: one client created about 96 runs a second.
TEST(FairAdmissionTest, BeginRunIsRateLimitedPerClientAndTheRefusalSaysWhenToRetry) {
  testing::TempDir tmp;
  ServiceLimits limits;
  limits.begins_per_minute = 60;
  limits.begin_burst = 3;
  limits.max_runs_per_client = 100;
  TrackingService svc = MakeService(tmp, limits);
  const Caller fast = Client("fast");
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(svc.BeginRun(Spec("r"), fast).ok()) << i;
  Result<BegunRun> refused = svc.BeginRun(Spec("r"), fast);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("too fast: the limit is 60 a minute, 3 at once"),
            std::string::npos)
      << refused.status().message();
  const std::string& why = refused.status().message();
  const size_t at = why.find("retry in ");
  ASSERT_NE(at, std::string::npos) << why;
  const double retry_s = std::atof(why.c_str() + at + 9);
  EXPECT_GT(retry_s, 0.0) << why;
  EXPECT_LE(retry_s, 1.0) << why;
  EXPECT_TRUE(svc.BeginRun(Spec("r"), Client("slow")).ok()) << "another client is not held up";
  EXPECT_TRUE(svc.BeginRun(Spec("r")).ok()) << "in process: not limited";
  std::this_thread::sleep_for(milliseconds(1100));
  EXPECT_TRUE(svc.BeginRun(Spec("r"), fast).ok()) << "a token came back";
}

}  // namespace
}  // namespace cdkf::server
