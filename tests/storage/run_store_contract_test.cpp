// The storage port's contract (run_store.h) checked on every store: SQLite on a file in a temp
// dir, and PostgreSQL on a private server (postgres_instance.h; skipped with a message when the
// `postgresql` package is not installed). run_store_test.cpp holds SQLite's own tests (its file,
// migrations, size limit, checkpointer).
#include <gtest/gtest.h>

#include <cmath>
#include <chrono>
#include <memory>
#include <thread>
#include <string>
#include <vector>

#include "cdkf/storage/sqlite_run_store.h"
#include "postgres_instance.h"
#include "run_store_rows.h"
#include "test_env.h"
#ifdef CDKF_HAVE_POSTGRES
#include "cdkf/storage/postgres_run_store.h"
#endif

namespace cdkf::storage {
namespace {

class RunStoreContractTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "postgresql") {
#ifdef CDKF_HAVE_POSTGRES
      std::string why;
      pg_ = testing::PostgresInstance::Get(&why);
      if (pg_ == nullptr) GTEST_SKIP() << why << ": PostgreSQL store tests skipped";
      location_ = pg_->NewDatabase(&why);
      ASSERT_FALSE(location_.empty()) << why;
#else
      GTEST_SKIP() << "built without libpq (apt-get install libpq-dev): PostgreSQL store tests "
                      "skipped";
#endif
    } else {
      location_ = tmp_.File("runs.db");
    }
    store_ = Open(false);
    ASSERT_TRUE(store_);
  }

  // A store on the test's database; `exclusive` as a server opens it. Null after a failure.
  std::unique_ptr<RunStore> Open(bool exclusive, Status* error = nullptr) {
    Status st;
    std::unique_ptr<RunStore> out;
    if (GetParam() == "sqlite") {
      OpenOptions o;
      o.exclusive = exclusive;
      Result<SqliteRunStore> s = SqliteRunStore::Open(location_, o);
      if (s.ok()) out = std::make_unique<SqliteRunStore>(std::move(*s));
      st = s.status();
    }
#ifdef CDKF_HAVE_POSTGRES
    if (GetParam() == "postgresql") {
      PostgresRunStore::Options o;
      o.exclusive = exclusive;
      Result<PostgresRunStore> s = PostgresRunStore::Open(location_, o);
      if (s.ok()) out = std::make_unique<PostgresRunStore>(std::move(*s));
      st = s.status();
    }
#endif
    if (error != nullptr) {
      *error = st;
    } else {
      EXPECT_TRUE(st.ok()) << st.ToString();
    }
    return out;
  }

  testing::TempDir tmp_;
  testing::PostgresInstance* pg_ = nullptr;
  std::string location_;  // file or connection URI
  std::unique_ptr<RunStore> store_;
};

TEST_P(RunStoreContractTest, ValuesRoundTripExactly) {
  RunStore& s = *store_;
  RunInfo info = SampleInfo();
  info.owner = "identity:alice";
  info.credential_sha256 = std::string(64, 'a');
  const int64_t run = *s.BeginRun(info);
  const std::vector<FrameRow> b0 = {Frame("0000", 0, 3), Frame("0000", 1, 0, false)};
  const std::vector<FrameRow> b1 = {Frame("0000", 2, 2), Frame("0001", 0, 1)};
  ASSERT_EQ(*s.CommitBatch(run, 0, b0), RunStore::CommitResult::kCommitted);
  ASSERT_EQ(*s.CommitBatch(run, 1, b1), RunStore::CommitResult::kCommitted);
  ASSERT_TRUE(s.FinishRun(run, RunStatus::kComplete, R"({"samota": 0.5})").ok());

  Result<RunRow> row = s.GetRun(run);
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  EXPECT_EQ(row->info, info);
  EXPECT_EQ(row->status, RunStatus::kComplete);
  EXPECT_EQ(row->frames, 4);
  EXPECT_EQ(row->created.size(), 24u) << row->created;  // 2026-12-22T02:39:25.707Z
  EXPECT_EQ(row->created.back(), 'Z');
  EXPECT_FALSE(row->finished.empty());
  EXPECT_EQ(*s.GetEvaluation(run), R"({"samota": 0.5})");

  Result<std::vector<TrackRow>> tracks = s.GetTracks(run, "0000");
  ASSERT_TRUE(tracks.ok()) << tracks.status().ToString();
  std::vector<TrackRow> expected = b0[0].track_rows;
  expected.insert(expected.end(), b1[0].track_rows.begin(), b1[0].track_rows.end());
  EXPECT_EQ(*tracks, expected);
  EXPECT_EQ(*s.GetTracks(run, "0000", 2), b1[0].track_rows);
  EXPECT_TRUE(s.GetTracks(run, "nope")->empty());
  const std::vector<FrameRow> frames = *s.GetFrames(run, "0000");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0], WithoutTracks(b0[0]));
  EXPECT_EQ(frames[1], WithoutTracks(b0[1]));  // no ground truth: -1 counts
  EXPECT_EQ(frames[2], WithoutTracks(b1[0]));
}

TEST_P(RunStoreContractTest, ABatchIsCommittedOnceAndWhole) {
  RunStore& s = *store_;
  const int64_t run = *s.BeginRun(SampleInfo());
  const std::string input("\0\x01\xff input bytes \x7f", 18);
  ASSERT_EQ(*s.CommitBatch(run, 0, {Frame("0000", 0, 2)}, input),
            RunStore::CommitResult::kCommitted);
  EXPECT_EQ(*s.CommitBatch(run, 0, {Frame("0000", 0, 2)}, input),
            RunStore::CommitResult::kAlreadyCommitted);
  // A duplicate track id in a frame: the whole batch is refused, nothing of it stored.
  FrameRow bad = Frame("0000", 2, 2);
  bad.track_rows[1].track_id = bad.track_rows[0].track_id;
  Result<RunStore::CommitResult> refused = s.CommitBatch(run, 1, {Frame("0000", 1, 1), bad}, "x");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), Status::Code::kInvalidArgument) << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("commit batch 1 of run " + std::to_string(run)),
            std::string::npos);
  EXPECT_EQ(s.GetRun(run)->frames, 1);
  EXPECT_EQ(s.GetFrames(run, "0000")->size(), 1u);
  // A frame stored by an earlier batch cannot come again.
  EXPECT_EQ(s.CommitBatch(run, 1, {Frame("0000", 0, 0)}).status().code(),
            Status::Code::kInvalidArgument);
  ASSERT_TRUE(s.CommitBatch(run, 1, {Frame("0000", 1, 1)}).ok());
  Result<std::vector<StoredBatch>> batches = s.GetBatches(run);
  ASSERT_TRUE(batches.ok()) << batches.status().ToString();
  ASSERT_EQ(batches->size(), 2u);
  EXPECT_TRUE((*batches)[0].has_input);
  EXPECT_EQ((*batches)[0].input, input);
  EXPECT_EQ((*batches)[0].frames, 1);
  EXPECT_FALSE((*batches)[1].has_input);
  // Not finite: refused before anything is written.
  FrameRow nan = Frame("0000", 2, 1);
  nan.track_rows[0].score = std::nan("");
  EXPECT_EQ(s.CommitBatch(run, 2, {nan}).status().code(), Status::Code::kInvalidArgument);
  EXPECT_EQ(s.GetRun(run)->frames, 2);
}

TEST_P(RunStoreContractTest, OnlyARunningRunTakesBatchesAndOnlyAStoppedOneReopens) {
  RunStore& s = *store_;
  EXPECT_EQ(s.CommitBatch(99, 0, {Frame("0000", 0, 1)}).status().code(), Status::Code::kNotFound);
  EXPECT_EQ(s.GetRun(99).status().code(), Status::Code::kNotFound);
  EXPECT_NE(s.GetRun(99).status().message().find("no run with id 99"), std::string::npos);
  EXPECT_EQ(s.GetTracks(99, "0000").status().code(), Status::Code::kNotFound);
  EXPECT_EQ(s.GetBatches(99).status().code(), Status::Code::kNotFound);
  const int64_t run = *s.BeginRun(SampleInfo());
  EXPECT_EQ(s.GetEvaluation(run).status().code(), Status::Code::kNotFound);
  EXPECT_EQ(s.ReopenRun(run).code(), Status::Code::kInvalidArgument);  // running
  ASSERT_TRUE(s.FinishRun(run, RunStatus::kFailed, R"({"error":"x"})").ok());
  const Status again = s.FinishRun(run, RunStatus::kComplete, "{}");
  EXPECT_NE(again.message().find("the run is failed, not running"), std::string::npos)
      << again.ToString();
  Result<RunStore::CommitResult> late = s.CommitBatch(run, 0, {Frame("0000", 0, 1)});
  EXPECT_NE(late.status().message().find("the run is failed, not running"), std::string::npos);
  ASSERT_TRUE(s.ReopenRun(run).ok());
  EXPECT_EQ(s.GetEvaluation(run).status().code(), Status::Code::kNotFound) << "cleared";
  ASSERT_TRUE(s.CommitBatch(run, 0, {Frame("0000", 0, 1)}).ok());
  ASSERT_TRUE(s.FinishRun(run, RunStatus::kComplete, "{}").ok());
  const Status complete = s.ReopenRun(run);
  EXPECT_NE(complete.message().find("the run is complete; only an interrupted or failed run"),
            std::string::npos)
      << complete.ToString();
}

TEST_P(RunStoreContractTest, ListRunsFiltersByNamePresetAndStatus) {
  RunStore& s = *store_;
  const int64_t a = *s.BeginRun(SampleInfo("sweep-a", "cdkf"));
  const int64_t b = *s.BeginRun(SampleInfo("sweep-b", "ab3dmot"));
  const int64_t c = *s.BeginRun(SampleInfo("other", "cdkf"));
  ASSERT_TRUE(s.FinishRun(b, RunStatus::kComplete, "{}").ok());
  auto ids = [&](const std::string& name, const std::string& preset,
                 std::optional<RunStatus> status) {
    std::vector<int64_t> out;
    Result<std::vector<RunRow>> rows = s.ListRuns(name, preset, status);
    EXPECT_TRUE(rows.ok()) << rows.status().ToString();
    if (rows.ok()) {
      for (const RunRow& r : *rows) out.push_back(r.id);
    }
    return out;
  };
  EXPECT_EQ(ids("", "", std::nullopt), (std::vector<int64_t>{a, b, c}));
  EXPECT_EQ(ids("sweep", "", std::nullopt), (std::vector<int64_t>{a, b}));
  EXPECT_EQ(ids("", "cdkf", std::nullopt), (std::vector<int64_t>{a, c}));
  EXPECT_EQ(ids("", "", RunStatus::kComplete), (std::vector<int64_t>{b}));
  EXPECT_EQ(ids("Sweep", "", std::nullopt), (std::vector<int64_t>{}));  // case-sensitive
}

// A server's open: one server at a time, and only it marks the runs left running interrupted.
TEST_P(RunStoreContractTest, AServersOpenIsExclusiveAndMarksLeftoverRunsInterrupted) {
  const int64_t run = *store_->BeginRun(SampleInfo());
  std::unique_ptr<RunStore> server = Open(true);
  ASSERT_TRUE(server);
  EXPECT_EQ(server->GetRun(run)->status, RunStatus::kInterrupted);
  Status refused;
  EXPECT_FALSE(Open(true, &refused));
  EXPECT_EQ(refused.code(), Status::Code::kIoError);
  EXPECT_NE(refused.message().find("in use by another cdkf-server ("), std::string::npos)
      << refused.ToString();
  EXPECT_NE(refused.message().find("pid " + std::to_string(::getpid())), std::string::npos)
      << refused.ToString();
  server.reset();  // gone: the next server gets in
  EXPECT_TRUE(Open(true));
}

TEST_P(RunStoreContractTest, AThousandFramesInBatches) {
  RunStore& s = *store_;
  const int64_t run = *s.BeginRun(SampleInfo());
  for (int b = 0; b < 10; ++b) {
    std::vector<FrameRow> batch;
    for (int i = 0; i < 100; ++i) batch.push_back(Frame("0000", b * 100 + i, 20));
    ASSERT_TRUE(s.CommitBatch(run, b, batch).ok());
  }
  EXPECT_EQ(s.GetRun(run)->frames, 1000);
  EXPECT_EQ(s.GetTracks(run, "0000")->size(), 20000u);
  EXPECT_EQ(s.GetFrames(run, "0000")->size(), 1000u);
}

#ifdef CDKF_HAVE_POSTGRES
// Several servers on one PostgreSQL database (cdkf-server --shared): a run is held by the
// server that began it while its lease lasts; another server's commits are refused; once the
// lease runs out another server claims it by a resume and the first is fenced off.
TEST(PostgresSharedTest, ARunIsHeldByOneServerUntilItsLeaseRunsOut) {
  std::string why;
  testing::PostgresInstance* pg = testing::PostgresInstance::Get(&why);
  if (pg == nullptr) GTEST_SKIP() << why << ": PostgreSQL store tests skipped";
  const std::string uri = pg->NewDatabase(&why);
  ASSERT_FALSE(uri.empty()) << why;
  auto open = [&](const std::string& id) {
    PostgresRunStore::Options o;
    o.shared = true;
    o.server_id = id;
    o.lease = std::chrono::seconds(1);
    Result<PostgresRunStore> s = PostgresRunStore::Open(uri, o);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    return std::make_unique<PostgresRunStore>(std::move(*s));
  };
  std::unique_ptr<PostgresRunStore> a = open("server-a"), b = open("server-b");
  const int64_t run = *a->BeginRun(SampleInfo());
  ASSERT_TRUE(a->CommitBatch(run, 0, {Frame("0000", 0, 1)}).ok());
  const Status fenced = b->CommitBatch(run, 1, {Frame("0000", 1, 1)}).status();
  EXPECT_NE(fenced.message().find("the run is held by server server-a"), std::string::npos)
      << fenced.ToString();
  EXPECT_FALSE(b->ReopenRun(run).ok()) << "claimed while its lease lasts";
  EXPECT_EQ(*a->RenewLeases(), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));  // a stops renewing: it is gone
  ASSERT_TRUE(b->ReopenRun(run).ok());                           // b claims it
  ASSERT_TRUE(b->CommitBatch(run, 1, {Frame("0000", 1, 1)}).ok());
  const Status late = a->CommitBatch(run, 2, {Frame("0000", 2, 1)}).status();
  EXPECT_NE(late.message().find("the run is held by server server-b"), std::string::npos)
      << late.ToString();
  EXPECT_EQ(*a->RenewLeases(), 0);
  EXPECT_EQ(*b->RenewLeases(), 1);
  EXPECT_EQ(b->GetRun(run)->frames, 2);
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  EXPECT_EQ(*a->ExpireLeases(), 1);
  EXPECT_EQ(a->GetRun(run)->status, RunStatus::kInterrupted);
}
#endif

INSTANTIATE_TEST_SUITE_P(Stores, RunStoreContractTest, ::testing::Values("sqlite", "postgresql"),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace cdkf::storage
