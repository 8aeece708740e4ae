// The storage port's contract (run_store.h) checked on every store: SQLite on a file in a temp
// dir, and PostgreSQL on a private server (postgres_instance.h; skipped with a message when the
// `postgresql` package is not installed). run_store_test.cpp holds SQLite's own tests (its file,
// migrations, size limit, checkpointer, statement chunks), and PostgresSharedTest below the
// shared mode's leases.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <tuple>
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
  info.agents_json = R"([{"name": "ego", "folder": "det/ego", "absolute": "/data/det/ego"}])";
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
  EXPECT_EQ(*tracks, Stored(expected));
  EXPECT_EQ(*s.GetTracks(run, "0000", 2), Stored(b1[0].track_rows));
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
  const std::vector<FrameInput> input = Input("0000", 0, 1);
  ASSERT_EQ(*s.CommitBatch(run, 0, {Frame("0000", 0, 2)}, input),
            RunStore::CommitResult::kCommitted);
  EXPECT_EQ(*s.CommitBatch(run, 0, {Frame("0000", 0, 2)}, input),
            RunStore::CommitResult::kAlreadyCommitted);
  // A duplicate track id in a frame: the whole batch is refused, nothing of it stored.
  FrameRow bad = Frame("0000", 2, 2);
  bad.track_rows[1].track_id = bad.track_rows[0].track_id;
  Result<RunStore::CommitResult> refused =
      s.CommitBatch(run, 1, {Frame("0000", 1, 1), bad}, Input("0000", 1, 2));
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
  EXPECT_TRUE(SameFrames((*batches)[0].input, input));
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

TEST_P(RunStoreContractTest, AStoreOpenedAgainHasWhatWasCommitted) {
  const int64_t run = *store_->BeginRun(SampleInfo());
  ASSERT_TRUE(
      store_->CommitBatch(run, 0, {Frame("0000", 0, 2), Frame("0000", 1, 3)}, Input("0000", 0, 2))
          .ok());
  ASSERT_TRUE(store_->FinishRun(run, RunStatus::kComplete, R"({"amota":0.5})").ok());
  store_.reset();  // the connection (or file) closed
  std::unique_ptr<RunStore> again = Open(false);
  ASSERT_TRUE(again);
  Result<RunRow> row = again->GetRun(run);
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  EXPECT_EQ(row->info, SampleInfo());
  EXPECT_EQ(row->status, RunStatus::kComplete);
  EXPECT_EQ(row->frames, 2);
  EXPECT_EQ(again->GetTracks(run, "0000")->size(), 5u);
  EXPECT_EQ(*again->GetEvaluation(run), R"({"amota":0.5})");
  EXPECT_TRUE(SameFrames((*again->GetBatches(run))[0].input, Input("0000", 0, 2)));
}

// Tracks come frame by frame, each frame's in the order it was committed (the tracker's output
// order, which cdkf track writes and cdkf export reproduces), with their class.
TEST_P(RunStoreContractTest, TracksComeOrderedByFrameThenAsCommitted) {
  RunStore& s = *store_;
  const int64_t run = *s.BeginRun(SampleInfo());
  FrameRow f5 = Frame("s", 5, 0);
  f5.track_rows = {Track("s", 5, 9), Track("s", 5, 2), Track("s", 5, 4)};
  f5.track_rows[1].type = 1;
  FrameRow f1 = Frame("s", 1, 0);
  f1.track_rows = {Track("s", 1, 3), Track("s", 1, 7)};
  f1.track_rows[0].type = 3;
  ASSERT_TRUE(s.CommitBatch(run, 0, {f5, f1}).ok());
  std::vector<std::tuple<int, int, int>> order;
  for (const TrackRow& t : *s.GetTracks(run, "s")) order.emplace_back(t.frame, t.track_id, t.type);
  EXPECT_EQ(order, (std::vector<std::tuple<int, int, int>>{
                       {1, 3, 3}, {1, 7, 2}, {5, 9, 2}, {5, 2, 1}, {5, 4, 2}}));
  std::vector<int> of_frame5;
  for (const TrackRow& t : *s.GetTracks(run, "s", 5)) of_frame5.push_back(t.track_id);
  EXPECT_EQ(of_frame5, (std::vector<int>{9, 2, 4}));
  std::vector<int> frames;
  for (const FrameRow& f : *s.GetFrames(run, "s")) frames.push_back(f.frame);
  EXPECT_EQ(frames, (std::vector<int>{1, 5}));
}

// Batches of many sizes, 0 to 40 tracks a frame: every row comes back as given, whatever the
// store's statements (SQLite's multi-row chunks, PostgreSQL's arrays).
TEST_P(RunStoreContractTest, BatchesOfEverySizeStoreEachRowAsGiven) {
  RunStore& s = *store_;
  const int64_t run = *s.BeginRun(SampleInfo());
  std::vector<FrameRow> want_frames;
  std::vector<TrackRow> want_tracks;
  int frame = 0, batch = 0;
  for (int n_frames : {1, 2, 3, 7, 31, 32, 33, 65}) {
    std::vector<FrameRow> rows;
    for (int i = 0; i < n_frames; ++i, ++frame) {
      FrameRow f = Frame("0007", frame, (frame * 7) % 41, frame % 3 != 0);
      for (TrackRow& t : f.track_rows) t.box.x += 0.001 * frame;
      rows.push_back(f);
      want_frames.push_back(WithoutTracks(f));
      want_tracks.insert(want_tracks.end(), f.track_rows.begin(), f.track_rows.end());
    }
    ASSERT_TRUE(s.CommitBatch(run, batch++, rows).ok()) << n_frames;
  }
  EXPECT_EQ(*s.GetFrames(run, "0007"), want_frames);
  EXPECT_EQ(*s.GetTracks(run, "0007"), Stored(want_tracks));
  EXPECT_EQ(s.GetRun(run)->frames, frame);
}

// Bad rows: refused with InvalidArgument naming the batch and the row, and nothing of the batch
// is stored; the corrected batch then commits.
TEST_P(RunStoreContractTest, ABadRowIsNamedAndNothingOfItsBatchIsStored) {
  RunStore& s = *store_;
  const int64_t run = *s.BeginRun(SampleInfo());
  auto refused = [&](const std::vector<FrameRow>& rows, const std::string& names) {
    Result<RunStore::CommitResult> r = s.CommitBatch(run, 0, rows, Input("0000", 0, 1));
    ASSERT_FALSE(r.ok()) << names;
    EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument) << r.status().ToString();
    EXPECT_NE(r.status().message().find("commit batch 0 of run " + std::to_string(run)),
              std::string::npos)
        << r.status().ToString();
    EXPECT_NE(r.status().message().find(names), std::string::npos) << r.status().ToString();
    EXPECT_EQ(s.GetRun(run)->frames, 0);
    EXPECT_TRUE(s.GetFrames(run, "0000")->empty());
    EXPECT_TRUE(s.GetTracks(run, "0000")->empty());
    EXPECT_TRUE(s.GetBatches(run)->empty());
  };
  FrameRow nan_box = Frame("0000", 0, 1);
  nan_box.track_rows[0].box.yaw = std::nan("");
  refused({nan_box}, "yaw is not finite");
  FrameRow foreign = Frame("0000", 0, 1);
  foreign.track_rows[0].frame = 1;  // a track row of another frame
  refused({foreign}, "0000/0");
  FrameRow negative = Frame("0000", 0, 0);
  negative.fp = -5;  // only -1 means "no ground truth"
  refused({negative}, "0000/0");
  // Eight frames, the sixth repeating the fifth (0000/4).
  std::vector<FrameRow> frames;
  for (int i = 0; i < 8; ++i) frames.push_back(Frame("0000", i == 5 ? 4 : i, 0));
  refused(frames, "0000/4");
  // 40 track rows, the 30th repeating a track id of its frame.
  std::vector<FrameRow> tracks = {Frame("0000", 0, 20), Frame("0000", 1, 20)};
  tracks[1].track_rows[9].track_id = 3;
  refused(tracks, "0000/1");
  tracks[1].track_rows[9].track_id = 10;
  ASSERT_TRUE(s.CommitBatch(run, 0, tracks).ok());
  EXPECT_EQ(s.GetTracks(run, "0000")->size(), 40u);
}

TEST_P(RunStoreContractTest, BeginCommitFinishListGetRoundTripExactValues) {
  RunStore& store = *store_;
  const RunInfo info = SampleInfo();
  Result<int64_t> run = store.BeginRun(info);
  ASSERT_TRUE(run.ok()) << run.status().ToString();

  Result<RunRow> running = store.GetRun(*run);
  ASSERT_TRUE(running.ok()) << running.status().ToString();
  EXPECT_EQ(running->id, *run);
  EXPECT_EQ(running->info, info);
  EXPECT_EQ(running->status, RunStatus::kRunning);
  const std::regex iso(R"(\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}\.\d{3}Z)");
  EXPECT_TRUE(std::regex_match(running->created, iso)) << running->created;
  EXPECT_EQ(running->finished, "");
  EXPECT_EQ(running->frames, 0);
  EXPECT_FALSE(store.GetEvaluation(*run).ok());

  const std::vector<FrameRow> batch0 = {Frame("0001", 0, 2), Frame("0001", 1, 0, false),
                                        Frame("0002", 0, 1)};
  const std::vector<FrameRow> batch1 = {Frame("0001", 2, 3)};
  Result<RunStore::CommitResult> c0 = store.CommitBatch(*run, 0, batch0);
  ASSERT_TRUE(c0.ok()) << c0.status().ToString();
  EXPECT_EQ(*c0, RunStore::CommitResult::kCommitted);
  Result<RunStore::CommitResult> c1 = store.CommitBatch(*run, 1, batch1);
  ASSERT_TRUE(c1.ok()) << c1.status().ToString();
  EXPECT_EQ(*c1, RunStore::CommitResult::kCommitted);

  const std::string eval = R"({"mota":0.61,"idsw":3})";
  Status fin = store.FinishRun(*run, RunStatus::kComplete, eval);
  ASSERT_TRUE(fin.ok()) << fin.ToString();

  Result<RunRow> done = store.GetRun(*run);
  ASSERT_TRUE(done.ok());
  EXPECT_EQ(done->info, info);
  EXPECT_EQ(done->status, RunStatus::kComplete);
  EXPECT_EQ(done->created, running->created);
  EXPECT_TRUE(std::regex_match(done->finished, iso)) << done->finished;
  EXPECT_GE(done->finished, done->created);
  EXPECT_EQ(done->frames, 4);
  Result<std::string> got_eval = store.GetEvaluation(*run);
  ASSERT_TRUE(got_eval.ok());
  EXPECT_EQ(*got_eval, eval);

  Result<std::vector<RunRow>> list = store.ListRuns();
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].id, *run);
  EXPECT_EQ((*list)[0].info, info);
  EXPECT_EQ((*list)[0].finished, done->finished);

  Result<std::vector<FrameRow>> frames = store.GetFrames(*run, "0001");
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  const std::vector<FrameRow> want = {WithoutTracks(batch0[0]), WithoutTracks(batch0[1]),
                                      WithoutTracks(batch1[0])};
  EXPECT_EQ(*frames, want);
  EXPECT_EQ((*frames)[1].tp, -1);  // no ground truth survives as -1
  EXPECT_EQ((*frames)[1].ids, -1);

  Result<std::vector<TrackRow>> tracks = store.GetTracks(*run, "0001");
  ASSERT_TRUE(tracks.ok());
  std::vector<TrackRow> want_tracks = batch0[0].track_rows;
  want_tracks.insert(want_tracks.end(), batch1[0].track_rows.begin(), batch1[0].track_rows.end());
  EXPECT_EQ(*tracks, Stored(want_tracks));  // ordered by frame then track id

  Result<std::vector<TrackRow>> one = store.GetTracks(*run, "0001", 2);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(*one, Stored(batch1[0].track_rows));
  Result<std::vector<TrackRow>> none = store.GetTracks(*run, "9999");
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST_P(RunStoreContractTest, CommitBatchIsIdempotent) {
  RunStore& store = *store_;
  const int64_t run = *store.BeginRun(SampleInfo());
  const std::vector<FrameRow> batch = {Frame("0000", 0, 4), Frame("0000", 1, 4)};
  Result<RunStore::CommitResult> first = store.CommitBatch(run, 7, batch);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_EQ(*first, RunStore::CommitResult::kCommitted);
  for (int resend = 0; resend < 3; ++resend) {
    Result<RunStore::CommitResult> again = store.CommitBatch(run, 7, batch);
    ASSERT_TRUE(again.ok()) << again.status().ToString();
    EXPECT_EQ(*again, RunStore::CommitResult::kAlreadyCommitted);
  }
  EXPECT_EQ(store.GetRun(run)->frames, 2);
  EXPECT_EQ(store.GetFrames(run, "0000")->size(), 2u);
  EXPECT_EQ(store.GetTracks(run, "0000")->size(), 8u);
}

TEST_P(RunStoreContractTest, FailingBatchRollsBackEntirely) {
  RunStore& store = *store_;
  const int64_t run = *store.BeginRun(SampleInfo());
  ASSERT_TRUE(store.CommitBatch(run, 2, {Frame("0000", 0, 1)}).ok());
  // The third frame repeats (0000, 2): the schema's primary key on (run, sequence, frame)
  // rejects it after two frames and their tracks were already inserted.
  const std::vector<FrameRow> bad = {Frame("0000", 1, 2), Frame("0000", 2, 2), Frame("0000", 2, 2)};
  Result<RunStore::CommitResult> r = store.CommitBatch(run, 3, bad);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kInvalidArgument);
  const std::string& msg = r.status().message();
  EXPECT_NE(msg.find("commit batch 3 of run " + std::to_string(run)), std::string::npos) << msg;
  EXPECT_NE(msg.find("0000/2"), std::string::npos) << msg;

  EXPECT_EQ(store.GetRun(run)->frames, 1);
  EXPECT_EQ(store.GetFrames(run, "0000")->size(), 1u);
  EXPECT_EQ(store.GetTracks(run, "0000")->size(), 1u);

  // The failed batch was not recorded: the corrected resend commits.
  Result<RunStore::CommitResult> fixed =
      store.CommitBatch(run, 3, {Frame("0000", 1, 2), Frame("0000", 2, 2)});
  ASSERT_TRUE(fixed.ok()) << fixed.status().ToString();
  EXPECT_EQ(*fixed, RunStore::CommitResult::kCommitted);
  EXPECT_EQ(store.GetRun(run)->frames, 3);
  EXPECT_EQ(store.GetTracks(run, "0000")->size(), 5u);
}

TEST_P(RunStoreContractTest, FrameStoredAgainInALaterBatchIsRejected) {
  RunStore& store = *store_;
  const int64_t run = *store.BeginRun(SampleInfo());
  ASSERT_TRUE(store.CommitBatch(run, 0, {Frame("0000", 0, 1)}).ok());
  Result<RunStore::CommitResult> r = store.CommitBatch(run, 1, {Frame("0000", 0, 1)});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(store.GetRun(run)->frames, 1);
}

TEST_P(RunStoreContractTest, CommitOrFinishOfUnknownOrFinishedRunFails) {
  RunStore& store = *store_;
  Result<RunStore::CommitResult> r = store.CommitBatch(42, 0, {Frame("0000", 0, 1)});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Status::Code::kNotFound);
  EXPECT_NE(r.status().message().find("42"), std::string::npos);
  Status s = store.FinishRun(42, RunStatus::kFailed, "{}");
  EXPECT_EQ(s.code(), Status::Code::kNotFound) << s.ToString();

  const int64_t run = *store.BeginRun(SampleInfo());
  EXPECT_EQ(store.FinishRun(run, RunStatus::kRunning, "{}").code(), Status::Code::kInvalidArgument);
  ASSERT_TRUE(store.FinishRun(run, RunStatus::kFailed, "{}").ok());
  s = store.FinishRun(run, RunStatus::kComplete, "{}");
  EXPECT_EQ(s.code(), Status::Code::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("failed, not running"), std::string::npos) << s.ToString();
  r = store.CommitBatch(run, 0, {Frame("0000", 0, 1)});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(store.GetRun(run)->status, RunStatus::kFailed);
}

TEST_P(RunStoreContractTest, ListRunsFilters) {
  RunStore& store = *store_;
  const int64_t a = *store.BeginRun(SampleInfo("v2v4real-cdkf-1", "cdkf"));
  const int64_t b = *store.BeginRun(SampleInfo("v2v4real-ab3dmot", "ab3dmot"));
  const int64_t c = *store.BeginRun(SampleInfo("sim-cdkf", "cdkf"));
  ASSERT_TRUE(store.FinishRun(b, RunStatus::kComplete, "{}").ok());
  ASSERT_TRUE(store.FinishRun(c, RunStatus::kFailed, "{}").ok());

  auto ids = [&](const std::string& name, const std::string& preset,
                 std::optional<RunStatus> status) {
    Result<std::vector<RunRow>> runs = store.ListRuns(name, preset, status);
    EXPECT_TRUE(runs.ok()) << runs.status().ToString();
    std::vector<int64_t> out;
    if (runs.ok()) {
      for (const RunRow& r : *runs) out.push_back(r.id);
    }
    return out;
  };
  using V = std::vector<int64_t>;
  EXPECT_EQ(ids("", "", std::nullopt), (V{a, b, c}));
  EXPECT_EQ(ids("v2v4real", "", std::nullopt), (V{a, b}));
  EXPECT_EQ(ids("", "cdkf", std::nullopt), (V{a, c}));
  EXPECT_EQ(ids("", "cd", std::nullopt), V{});  // preset matches exactly
  EXPECT_EQ(ids("", "", RunStatus::kRunning), V{a});
  EXPECT_EQ(ids("", "", RunStatus::kComplete), V{b});
  EXPECT_EQ(ids("cdkf", "cdkf", RunStatus::kFailed), V{c});
  EXPECT_EQ(ids("v2v4real", "cdkf", RunStatus::kFailed), V{});
  EXPECT_EQ(ids("%", "", std::nullopt), V{});  // no LIKE wildcards
}

// Issue 29, item 8: a page of 5 runs read all 300,000. The page is the store's: by id, either
// way, offset and limit, after an id, of one owner, with each run's tags; the count ignores the
// page.
TEST_P(RunStoreContractTest, ListRunsPagesInTheStoreAndCountRunsIgnoresThePage) {
  RunStore& store = *store_;
  std::vector<int64_t> ids;
  for (int i = 0; i < 7; ++i) {
    RunInfo info = SampleInfo("page-" + std::to_string(i), "cdkf");
    info.owner = i % 2 == 0 ? "even" : "odd";
    info.tags = {{"i", std::to_string(i)}};
    ids.push_back(*store.BeginRun(info));
  }
  auto page = [&](RunFilter f) {
    Result<std::vector<RunRow>> runs = store.ListRuns(f);
    EXPECT_TRUE(runs.ok()) << runs.status().ToString();
    std::vector<std::pair<int64_t, std::string>> out;
    if (runs.ok())
      for (const RunRow& r : *runs) out.emplace_back(r.id, r.info.tags.at("i"));
    return out;
  };
  using P = std::vector<std::pair<int64_t, std::string>>;
  RunFilter f;
  f.limit = 2;
  f.offset = 1;
  EXPECT_EQ(page(f), (P{{ids[1], "1"}, {ids[2], "2"}}));
  f.descending = true;
  EXPECT_EQ(page(f), (P{{ids[5], "5"}, {ids[4], "4"}}));
  f.owner = "even";
  EXPECT_EQ(page(f), (P{{ids[4], "4"}, {ids[2], "2"}}));
  EXPECT_EQ(*store.CountRuns(f), 4);
  f = RunFilter{};
  f.after_id = ids[4];
  EXPECT_EQ(page(f), (P{{ids[5], "5"}, {ids[6], "6"}}));
  EXPECT_EQ(*store.CountRuns(f), 2);
  f = RunFilter{};
  f.tags = {{"i", std::string("3")}};
  EXPECT_EQ(*store.CountRuns(f), 1);
  f.limit = -1;
  EXPECT_EQ(store.ListRuns(f).status().code(), Status::Code::kInvalidArgument);
}

TEST_P(RunStoreContractTest, GetRunOfMissingIdIsNotFoundNamingTheId) {
  RunStore& store = *store_;
  Result<RunRow> row = store.GetRun(12345);
  ASSERT_FALSE(row.ok());
  EXPECT_EQ(row.status().code(), Status::Code::kNotFound);
  EXPECT_NE(row.status().message().find("12345"), std::string::npos) << row.status().message();
  EXPECT_EQ(store.GetEvaluation(12345).status().code(), Status::Code::kNotFound);
  EXPECT_EQ(store.GetTracks(12345, "0000").status().code(), Status::Code::kNotFound);
  EXPECT_EQ(store.GetFrames(12345, "0000").status().code(), Status::Code::kNotFound);
}

TEST_P(RunStoreContractTest, SequencesAreThoseWithFramesSorted) {
  RunStore& s = *store_;
  const int64_t run = *s.BeginRun(SampleInfo());
  EXPECT_TRUE(s.GetSequences(run)->empty());
  ASSERT_TRUE(s.CommitBatch(run, 0, {Frame("0010", 0, 1), Frame("0002", 0, 0)}).ok());
  ASSERT_TRUE(s.CommitBatch(run, 1, {Frame("0002", 1, 2), Frame("a-b", 0, 0)}).ok());
  EXPECT_EQ(*s.GetSequences(run), (std::vector<std::string>{"0002", "0010", "a-b"}));
  EXPECT_EQ(s.GetSequences(99).status().code(), Status::Code::kNotFound);
}

#ifdef CDKF_HAVE_POSTGRES
// Several servers on one PostgreSQL database (cdkf-server --shared): a run is held by the
// server that began it while its lease lasts; another server's commits are refused; once the
// lease runs out another server claims it by a resume and the first is fenced off.
// Issue 30: SQLite gave the newest run's id, once deleted, to the next run, so a note citing
// "run 2" silently pointed at another run. No store gives an id twice, also after reopening.
TEST_P(RunStoreContractTest, ADeletedRunsIdIsNeverGivenAgain) {
  const int64_t first = *store_->BeginRun(SampleInfo());
  const int64_t newest = *store_->BeginRun(SampleInfo());
  ASSERT_TRUE(store_->FinishRun(newest, RunStatus::kComplete, "{}").ok());
  ASSERT_TRUE(store_->DeleteRun(newest).ok());
  const int64_t next = *store_->BeginRun(SampleInfo());
  EXPECT_GT(next, newest);
  ASSERT_TRUE(store_->FinishRun(next, RunStatus::kComplete, "{}").ok());
  ASSERT_TRUE(store_->DeleteRun(next).ok());
  store_.reset();
  store_ = Open(false);
  ASSERT_TRUE(store_);
  const int64_t after_reopen = *store_->BeginRun(SampleInfo());
  EXPECT_GT(after_reopen, next);
  EXPECT_TRUE(store_->GetRun(first).ok());
}

// Inputs are stored once (issue 30 item 5): a second run of the same frames, in other batches,
// stores no part again; a run on the ego alone shares the ego's parts and the labels; a part
// goes with the last batch that names it, and each run's frames come back bit for bit whatever
// was deleted before.
TEST_P(RunStoreContractTest, AnInputIsStoredOnceAndGoesWithTheLastRunThatUsesIt) {
  RunStore& s = *store_;
  const std::vector<FrameInput> frames = Input("0000", 0, 12);
  auto rows = [](const std::vector<FrameInput>& in) {
    std::vector<FrameRow> out;
    for (const FrameInput& f : in) out.push_back(Frame(f.sequence, f.frame, 2));
    return out;
  };
  auto commit = [&](int64_t run, const std::vector<FrameInput>& in, size_t per_batch) {
    int64_t batch = 0;
    for (size_t first = 0; first < in.size(); first += per_batch, ++batch) {
      const std::vector<FrameInput> part(
          in.begin() + static_cast<std::ptrdiff_t>(first),
          in.begin() + static_cast<std::ptrdiff_t>(std::min(in.size(), first + per_batch)));
      ASSERT_TRUE(s.CommitBatch(run, batch, rows(part), part).ok());
    }
    ASSERT_TRUE(s.FinishRun(run, RunStatus::kComplete, "{}").ok());
  };
  auto stats = [&] {
    Result<InputStats> st = s.GetInputStats();
    EXPECT_TRUE(st.ok()) << st.status().ToString();
    return st.ok() ? *st : InputStats{};
  };
  auto frames_of = [&](int64_t run) {
    std::vector<FrameInput> out;
    Result<std::vector<StoredBatch>> b = s.GetBatches(run);
    EXPECT_TRUE(b.ok()) << b.status().ToString();
    if (b.ok())
      for (const StoredBatch& batch : *b)
        out.insert(out.end(), batch.input.begin(), batch.input.end());
    return out;
  };

  const int64_t first = *s.BeginRun(SampleInfo("first"));
  commit(first, frames, 5);
  const InputStats once = stats();
  // Input's frames repeat their detections every batch position and their labels' boxes; at the
  // least each frame's labels (which name its frame) are a part of their own.
  EXPECT_GE(once.parts, 12);
  EXPECT_GT(once.bytes, 0);

  const int64_t second = *s.BeginRun(SampleInfo("second"));
  commit(second, frames, 4);  // other batches, the same frames
  const InputStats twice = stats();
  EXPECT_EQ(twice.parts, once.parts);
  EXPECT_EQ(twice.bytes, once.bytes);
  EXPECT_GT(twice.references, once.references);

  std::vector<FrameInput> ego_only = frames;
  for (FrameInput& f : ego_only) f.agents.resize(1);
  const int64_t ego = *s.BeginRun(SampleInfo("ego"));
  commit(ego, ego_only, 12);
  EXPECT_EQ(stats().parts, once.parts);  // its agent's parts and the labels were there

  ASSERT_TRUE(s.DeleteRun(first).ok());
  EXPECT_EQ(stats().parts, once.parts);  // all still used by the second run
  EXPECT_TRUE(SameFrames(frames_of(second), frames));
  ASSERT_TRUE(s.DeleteRun(second).ok());
  const InputStats left = stats();
  EXPECT_LT(left.parts, once.parts);  // the second agent's parts went with their last run
  EXPECT_GT(left.parts, 0);
  EXPECT_TRUE(SameFrames(frames_of(ego), ego_only));
  ASSERT_TRUE(s.DeleteRun(ego).ok());
  const InputStats none = stats();
  EXPECT_EQ(none.parts, 0);
  EXPECT_EQ(none.bytes, 0);
  EXPECT_EQ(none.references, 0);
}

// Tracks come back at the result files' precision (track_codec.h): "%f" of every value is what
// it printed of the value committed, so an export is byte for byte what the tracker wrote.
TEST_P(RunStoreContractTest, TracksComeBackAtTheResultFilesPrecision) {
  RunStore& s = *store_;
  const int64_t run = *s.BeginRun(SampleInfo());
  FrameRow f = Frame("0000", 0, 3);
  f.track_rows[0].box.x = 0.1234565;   // a tie of the decimal: printf's rounding decides
  f.track_rows[0].box.y = -4e-7;       // prints "-0.000000": its bit pattern is kept
  f.track_rows[1].box.z = 12345678.9;  // beyond 1e7: kept exactly
  f.track_rows[2].score = 0.552363;    // a detector's score: exact
  ASSERT_TRUE(s.CommitBatch(run, 0, {f}).ok());
  Result<std::vector<TrackRow>> got = s.GetTracks(run, "0000");
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  ASSERT_EQ(got->size(), 3u);
  auto printed = [](double v) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%f", v);
    return std::string(buf);
  };
  for (size_t k = 0; k < 3; ++k) {
    const TrackRow &a = f.track_rows[k], &b = (*got)[k];
    EXPECT_EQ(b.track_id, a.track_id);
    for (auto [x, y] : {std::pair{a.box.x, b.box.x},
                        {a.box.y, b.box.y},
                        {a.box.z, b.box.z},
                        {a.box.l, b.box.l},
                        {a.box.w, b.box.w},
                        {a.box.h, b.box.h},
                        {a.box.yaw, b.box.yaw},
                        {a.score, b.score}}) {
      EXPECT_EQ(printed(x), printed(y)) << x << " came back as " << y;
    }
  }
  EXPECT_EQ((*got)[0].box.y, -4e-7);
  EXPECT_EQ((*got)[1].box.z, 12345678.9);
  EXPECT_EQ((*got)[2].score, 0.552363);
}

#ifdef CDKF_HAVE_POSTGRES
// Migration 005 of a database that version 4 left: every stored input moves into parts (bit for
// bit), one that does not decode is kept and a replay is told why, every track row moves into
// its batch's block in its output order, and the old tables are gone.
TEST(PostgresMigrationTest, AVersion4DatabaseKeepsItsInputsAndTracks) {
  std::string why;
  testing::PostgresInstance* pg = testing::PostgresInstance::Get(&why);
  if (pg == nullptr) GTEST_SKIP() << why << ": PostgreSQL store tests skipped";
  const std::string uri = pg->NewDatabase(&why);
  ASSERT_FALSE(uri.empty()) << why;
  std::string schema;
  for (const char* f : {"001_initial.sql", "002_commit_function.sql", "003_run_history.sql",
                        "004_run_agents.sql"}) {
    std::ifstream in(std::string(CDKF_SAMPLE_DIR) + "/../../schema/sql/postgresql/" + f);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_FALSE(text.empty()) << f;
    schema += text + "\n";
  }
  const std::vector<FrameInput> input = Input("0000", 0, 2);
  const std::string hex = Hex(EncodeLegacyFrames(input));
  const std::string run =
      "INSERT INTO runs (name, preset, config_json, dataset, protocol, iou, software_version, "
      "status, created, frames) VALUES ('old', 'cdkf', '{}', 'd', '3d', 0.25, 'v1', "
      "'interrupted', '2026-01-01T00:00:00.000Z', 2);";
  const std::string rows =
      "CREATE TABLE cdkf_schema (version INTEGER NOT NULL);"
      "INSERT INTO cdkf_schema VALUES (1), (2), (3), (4);" +
      run + run +
      "INSERT INTO batches VALUES (1, 0, 2, '2026-01-01T00:00:00.000Z'),"
      " (2, 0, 1, '2026-01-01T00:00:00.000Z');"
      "INSERT INTO batch_inputs VALUES (1, 0, decode('" +
      hex +
      "', 'hex')),"
      " (2, 0, decode('00ff', 'hex'));"
      "INSERT INTO frames VALUES (1, 0, '0000', 0, 3, 2, 2, 1, 0, 0, 0, 0.5),"
      " (1, 0, '0000', 1, 3, 2, 1, 1, 0, 0, 0, 0.5), (2, 0, '0000', 0, 3, 2, 0, 1, 0, 0, 0, 0.5);"
      "INSERT INTO tracks (run_id, sequence, frame, track_id, x, y, z, l, w, h, yaw, score,"
      " ordinal, type) VALUES (1, '0000', 0, 7, 0.333333333, 2, 3, 4, 2, 1.5, 0.1, 0.9, 1, 2),"
      " (1, '0000', 0, 3, -20.6915260844201, 2, 3, 4, 2, 1.5, 0.1, 0.8, 0, 1),"
      " (1, '0000', 1, 7, 1, 2, 3, 4, 2, 1.5, 0.1, 0.9, 0, 2);";
  ASSERT_TRUE(pg->RunSql(uri, schema + rows, &why)) << why;

  Result<PostgresRunStore> store = PostgresRunStore::Open(uri);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  Result<std::vector<StoredBatch>> batches = store->GetBatches(1);
  ASSERT_TRUE(batches.ok()) << batches.status().ToString();
  ASSERT_EQ(batches->size(), 1u);
  EXPECT_TRUE(SameFrames((*batches)[0].input, input));
  Result<std::vector<StoredBatch>> kept = store->GetBatches(2);
  ASSERT_FALSE(kept.ok());
  EXPECT_NE(kept.status().message().find("the input stored by a version before schema 8"),
            std::string::npos)
      << kept.status().ToString();
  Result<std::vector<TrackRow>> tracks = store->GetTracks(1, "0000");
  ASSERT_TRUE(tracks.ok()) << tracks.status().ToString();
  ASSERT_EQ(tracks->size(), 3u);
  EXPECT_EQ((*tracks)[0].track_id, 3);  // frame 0 in its output order (ordinal), then frame 1
  EXPECT_EQ((*tracks)[0].type, 1);
  EXPECT_EQ((*tracks)[0].box.x, -20.691526);
  EXPECT_EQ((*tracks)[1].track_id, 7);
  EXPECT_EQ((*tracks)[1].box.x, 0.333333);
  EXPECT_EQ((*tracks)[2].frame, 1);
  Result<InputStats> stats = store->GetInputStats();
  ASSERT_TRUE(stats.ok()) << stats.status().ToString();
  EXPECT_EQ(stats->parts, 2 * 2 + 2 + 1);  // 2 frames x 2 agents, 2 frames' labels, the kept one
  EXPECT_FALSE(pg->RunSql(uri, "SELECT 1 FROM legacy_tracks;", &why));
  EXPECT_FALSE(pg->RunSql(uri, "SELECT 1 FROM legacy_batch_inputs;", &why));
  // The run goes on under the new schema.
  ASSERT_TRUE(store->ReopenRun(1).ok());
  ASSERT_TRUE(store->CommitBatch(1, 1, {Frame("0000", 2, 1)}, Input("0000", 2, 1)).ok());
  EXPECT_EQ(store->GetBatches(1)->size(), 2u);
  // Deleting the runs removes every part, the kept one included.
  ASSERT_TRUE(store->FinishRun(1, RunStatus::kComplete, "{}").ok());
  ASSERT_TRUE(store->DeleteRun(1).ok());
  ASSERT_TRUE(store->DeleteRun(2).ok());
  EXPECT_EQ(store->GetInputStats()->parts, 0);
}
#endif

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
