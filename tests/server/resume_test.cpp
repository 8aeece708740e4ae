// Resuming runs: the sample's frames round-trip exactly through the store's input encoding
// (storage/input_codec.h, whose own tests are tests/storage/input_codec_test.cpp); a run whose
// server died (store reopened) or whose commit failed (a full database) is rebuilt by replay and
// continued, and then equals an uninterrupted run in tracks, per-frame rows and evaluation.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <limits>
#include <optional>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/storage/input_codec.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "cdkf/storage/track_codec.h"
#include "server/submit_frames.h"
#include "test_env.h"
#include "tmpfs.h"

namespace cdkf::server {
namespace {

const std::vector<FrameInput>& SampleInputs() {
  static const std::vector<FrameInput> inputs = [] {
    const std::string dir = CDKF_SAMPLE_DIR;
    std::vector<FrameInput> out;
    const std::vector<dataset::SeqmapEntry> seqmap = *dataset::ReadSeqmap(dir + "/seqmap.txt");
    for (const auto& e : seqmap) {
      const tracker::AgentFrames frames =
          *dataset::ReadAgentFrames({dir + "/detection/ego", dir + "/detection/1"}, e);
      const auto labels = *dataset::ReadTrackingFile(dir + "/label/" + e.name + ".txt",
                                                     dataset::TrackingFileKind::kLabels);
      for (int f = 0; f < e.num_frames(); ++f) {
        FrameInput in;
        in.sequence = e.name;
        in.frame = e.first + f;
        in.timestamp = 0.1 * in.frame;
        in.agents.resize(2);
        in.agents[0].detections = frames[0][f];
        in.agents[1].detections = frames[1][f];
        in.agents[1].ego_T_agent = {0.25, -0.5, 0.01};
        in.has_ground_truth = true;
        for (const auto& o : labels)
          if (o.frame == in.frame) in.ground_truth.push_back(o);
        out.push_back(std::move(in));
      }
    }
    return out;
  }();
  return inputs;
}

// The sample with agent 1 two frames late (issue 35): frame f carries its boxes of frame f - 2
// of the same sequence, aged 0.2 s, as cdkf submit --agent-delay 1=2 sends them.
const std::vector<FrameInput>& LateInputs() {
  static const std::vector<FrameInput> inputs = [] {
    std::vector<FrameInput> out = SampleInputs();
    for (size_t i = out.size(); i-- > 0;) {
      const bool same_sequence = i >= 2 && out[i - 2].sequence == out[i].sequence;
      out[i].agents[1].detections =
          same_sequence ? out[i - 2].agents[1].detections : std::vector<tracker::Detection>{};
      out[i].agents[1].age = same_sequence ? 0.2 : 0.0;
    }
    return out;
  }();
  return inputs;
}

bool SameBits(double a, double b) {
  return std::bit_cast<uint64_t>(a) == std::bit_cast<uint64_t>(b);
}

TEST(StoredInputTest, TheSampleRoundTripsBitForBit) {
  std::vector<FrameInput> in(SampleInputs().begin(), SampleInputs().begin() + 5);
  in[0].timestamp = -0.0;
  in[0].agents[0].detections[0].score = std::numeric_limits<double>::denorm_min();
  in[1].agents[1].ego_T_agent.yaw = std::numeric_limits<double>::quiet_NaN();
  in[2].has_ground_truth = false;
  in[2].ground_truth.clear();
  in[3].agents.push_back({});  // an agent without detections
  const storage::EncodedInput stored = storage::EncodeInput(in);
  Result<std::vector<FrameInput>> out =
      storage::DecodeInput(stored.manifest, stored.parts, "the sample");
  ASSERT_TRUE(out.ok()) << out.status().ToString();
  ASSERT_EQ(out->size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    const FrameInput &a = in[i], &b = (*out)[i];
    EXPECT_EQ(a.sequence, b.sequence);
    EXPECT_EQ(a.frame, b.frame);
    EXPECT_TRUE(SameBits(a.timestamp, b.timestamp));
    EXPECT_EQ(a.has_ground_truth, b.has_ground_truth);
    ASSERT_EQ(a.agents.size(), b.agents.size());
    for (size_t g = 0; g < a.agents.size(); ++g) {
      EXPECT_TRUE(SameBits(a.agents[g].ego_T_agent.yaw, b.agents[g].ego_T_agent.yaw));
      EXPECT_TRUE(SameBits(a.agents[g].ego_T_agent.tx, b.agents[g].ego_T_agent.tx));
      ASSERT_EQ(a.agents[g].detections.size(), b.agents[g].detections.size());
      for (size_t d = 0; d < a.agents[g].detections.size(); ++d) {
        const auto &x = a.agents[g].detections[d], &y = b.agents[g].detections[d];
        EXPECT_TRUE(SameBits(x.score, y.score));
        EXPECT_EQ(x.type, y.type);
        EXPECT_EQ(std::memcmp(&x.box, &y.box, sizeof(Box3D)), 0);
      }
    }
    ASSERT_EQ(a.ground_truth.size(), b.ground_truth.size());
    for (size_t g = 0; g < a.ground_truth.size(); ++g) {
      EXPECT_EQ(a.ground_truth[g].track_id, b.ground_truth[g].track_id);
      EXPECT_EQ(a.ground_truth[g].type, b.ground_truth[g].type);
      EXPECT_EQ(std::memcmp(&a.ground_truth[g].box, &b.ground_truth[g].box, sizeof(Box3D)), 0);
    }
  }
  // Encoded again, the same manifest and parts (content addresses do not depend on anything but
  // the values).
  const storage::EncodedInput again = storage::EncodeInput(*out);
  EXPECT_EQ(again.manifest, stored.manifest);
  ASSERT_EQ(again.parts.size(), stored.parts.size());
  for (size_t k = 0; k < again.parts.size(); ++k)
    EXPECT_EQ(again.parts[k].sha256, stored.parts[k].sha256);
  const storage::EncodedInput none = storage::EncodeInput({});
  EXPECT_TRUE(storage::DecodeInput(none.manifest, none.parts, "none")->empty());
}

struct Harness {
  testing::TempDir tmp;
  std::string path = tmp.File("cdkf.sqlite");

  TrackingService Open(int64_t max_bytes = 0) const {
    storage::OpenOptions o;
    o.max_size_bytes = max_bytes;
    Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(path, o);
    EXPECT_TRUE(store.ok()) << store.status().ToString();
    return TrackingService(std::make_unique<storage::SqliteRunStore>(std::move(*store)), "test");
  }
};

// Submits frames [from, to) of `in` in batches of `size` numbered from `first_batch`.
void SubmitRange(TrackingService& svc, int64_t run, int64_t first_batch, size_t from, size_t to,
                 size_t size, const std::vector<FrameInput>& in = SampleInputs()) {
  int64_t batch = first_batch;
  for (size_t i = from; i < to; i += size, ++batch) {
    const std::vector<FrameInput> b(in.begin() + i, in.begin() + std::min(to, i + size));
    Result<BatchAck> ack = SubmitFrames(svc, run, batch, b);
    ASSERT_TRUE(ack.ok()) << ack.status().ToString();
  }
}

RunSpec Spec(const std::string& preset) {
  RunSpec spec;
  spec.name = "resume-" + preset;
  spec.preset = preset;
  return spec;
}

// A size limit with room for about half of a run of the sample: what the file and its
// write-ahead log hold after its first half (the store's own measure of a full database), so the
// tests fill it whatever the encoding of what is stored.
int64_t RoomForHalfTheRun(const std::string& preset) {
  Harness probe;
  TrackingService svc = probe.Open();
  const int64_t run = *svc.BeginRun(Spec(preset));
  SubmitRange(svc, run, 0, 0, SampleInputs().size() / 2, 8);
  std::error_code ec;
  const auto wal = std::filesystem::file_size(probe.path + "-wal", ec);
  return static_cast<int64_t>(std::filesystem::file_size(probe.path) + (ec ? 0 : wal));
}

struct Outcome {
  std::string evaluation;
  std::vector<storage::TrackRow> tracks;
  std::vector<storage::FrameRow> frames;
};

Outcome Collect(const std::string& path, int64_t run, const std::string& evaluation) {
  Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(path);
  EXPECT_TRUE(store.ok());
  Outcome o;
  o.evaluation = evaluation;
  for (const char* seq : {"0000", "0001", "0002"}) {
    const std::vector<storage::TrackRow> tracks = *store->GetTracks(run, seq);
    const std::vector<storage::FrameRow> frames = *store->GetFrames(run, seq);
    o.tracks.insert(o.tracks.end(), tracks.begin(), tracks.end());
    for (storage::FrameRow f : frames) {
      f.processing_ms = 0;  // timing differs between runs
      o.frames.push_back(f);
    }
  }
  return o;
}

Outcome Uninterrupted(const std::string& preset) {
  Harness h;
  TrackingService svc = h.Open();
  const int64_t run = *svc.BeginRun(Spec(preset));
  SubmitRange(svc, run, 0, 0, SampleInputs().size(), 16);
  const std::string evaluation = *svc.EndRun(run);
  return Collect(h.path, run, evaluation);
}

class ResumeTest : public ::testing::TestWithParam<const char*> {};

TEST_P(ResumeTest, AfterACrashTheResumedRunEqualsAnUninterruptedOne) {
  const std::string preset = GetParam();
  const Outcome expected = Uninterrupted(preset);
  ASSERT_EQ(SampleInputs().size(), 120u);
  Harness h;
  int64_t run = 0;
  {
    TrackingService svc = h.Open();
    run = *svc.BeginRun(Spec(preset));
    SubmitRange(svc, run, 0, 0, 48, 16);  // batches 0..2; frame 48 is inside sequence 0001
  }  // the "server" dies: the run is left running and becomes interrupted on the next open
  {
    TrackingService svc = h.Open();
    EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kInterrupted);
    Result<ResumePoint> p = svc.ResumeRun(run);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    EXPECT_TRUE(p->replayed);
    EXPECT_EQ(p->next_batch, 3);
    EXPECT_EQ(p->frames_committed, 48);
    EXPECT_EQ(p->sequence, "0001");
    EXPECT_EQ(p->frame, 7);
    EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kRunning);
    // Asking again reports the same place without replaying.
    Result<ResumePoint> again = svc.ResumeRun(run);
    ASSERT_TRUE(again.ok());
    EXPECT_FALSE(again->replayed);
    EXPECT_EQ(again->next_batch, 3);
    // A resent old batch is still a duplicate, a batch from the future is refused.
    EXPECT_TRUE(SubmitFrames(svc, run, 1, std::vector<FrameInput>{})->duplicate);
    EXPECT_FALSE(SubmitFrames(svc, run, 5, std::vector<FrameInput>{}).ok());
    SubmitRange(svc, run, 3, 48, 80, 10);  // other batch sizes after the resume are fine
    // A second crash, a second resume.
  }
  std::string evaluation;
  {
    TrackingService svc = h.Open();
    Result<ResumePoint> p = svc.ResumeRun(run);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    EXPECT_EQ(p->next_batch, 7);
    EXPECT_EQ(p->frames_committed, 80);
    SubmitRange(svc, run, 7, 80, 120, 64);
    Result<std::string> e = svc.EndRun(run);
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    evaluation = *e;
    EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kComplete);
    EXPECT_FALSE(svc.ResumeRun(run).ok());  // complete: nothing to resume
  }
  const Outcome got = Collect(h.path, run, evaluation);
  EXPECT_EQ(got.evaluation, expected.evaluation);
  EXPECT_EQ(got.tracks, expected.tracks);
  EXPECT_EQ(got.frames, expected.frames);
}

TEST_P(ResumeTest, AFullDatabaseFailsTheRunLoudlyAndItResumesOnceThereIsRoom) {
  const std::string preset = GetParam();
  const Outcome expected = Uninterrupted(preset);
  const int64_t room = RoomForHalfTheRun(preset);
  Harness h;
  int64_t run = 0, acknowledged = 0;
  {
    TrackingService svc = h.Open(room);  // room for part of the run only
    run = *svc.BeginRun(Spec(preset));
    const std::vector<FrameInput>& in = SampleInputs();
    Status failure;
    for (int64_t b = 0; b * 8 < static_cast<int64_t>(in.size()); ++b) {
      const std::vector<FrameInput> batch(in.begin() + b * 8, in.begin() + (b + 1) * 8);
      Result<BatchAck> ack = SubmitFrames(svc, run, b, batch);
      if (!ack.ok()) {
        failure = ack.status();
        break;
      }
      acknowledged = ack->frames_committed;
    }
    ASSERT_FALSE(failure.ok()) << "the database never filled";
    EXPECT_NE(failure.message().find("database or disk is full"), std::string::npos)
        << failure.ToString();
    EXPECT_GT(acknowledged, 0);
    // Loud: the run is failed with the error as its evaluation, and takes nothing more.
    Result<storage::RunRow> row = svc.GetRun(run);
    EXPECT_EQ(row->status, storage::RunStatus::kFailed);
    EXPECT_EQ(row->frames, acknowledged);
    EXPECT_NE(svc.GetEvaluation(run)->find("database or disk is full"), std::string::npos);
    EXPECT_FALSE(SubmitFrames(svc, run, acknowledged / 8, std::vector<FrameInput>{}).ok());
    EXPECT_FALSE(svc.EndRun(run).ok()) << "a failed run must not end complete";
    EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kFailed);
  }
  TrackingService svc = h.Open();  // room again
  Result<ResumePoint> p = svc.ResumeRun(run);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->frames_committed, acknowledged);
  EXPECT_EQ(p->next_batch, acknowledged / 8);
  SubmitRange(svc, run, p->next_batch, static_cast<size_t>(acknowledged), SampleInputs().size(), 8);
  const Outcome got = Collect(h.path, run, *svc.EndRun(run));
  EXPECT_EQ(got.evaluation, expected.evaluation);
  EXPECT_EQ(got.tracks, expected.tracks);
  EXPECT_EQ(got.frames, expected.frames);
}

// Fills the file system of `dir` to its last byte with a file `dir`/filler.
void FillDisk(const std::string& dir) {
  std::FILE* f = std::fopen((dir + "/filler").c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::setvbuf(f, nullptr, _IONBF, 0);
  const std::string block(4096, '\0');
  for (size_t n = block.size(); n >= 1; n /= 2)
    while (std::fwrite(block.data(), 1, n, f) == n) {
    }
  std::fclose(f);
}

// A full disk refuses the run's failed status as well as its commit (the WAL cannot grow; this
// store has no checkpointer, so it cannot restart either). The service still reports the run as
// failed with its error, a resume is refused until the status is stored, and the status is
// stored once there is room; then the run resumes and equals an uninterrupted one.
TEST_P(ResumeTest, AFailedStatusTheDiskRefusesIsReportedFromMemoryAndStoredOnceThereIsRoom) {
  const std::string preset = GetParam();
  const Outcome expected = Uninterrupted(preset);
  testing::TempDir tmp;
  testing::Tmpfs disk(tmp.File("disk"), "4m");
  if (!disk.ok()) GTEST_SKIP() << "cannot mount a small tmpfs here (" << disk.why() << ")";
  const std::string path = tmp.File("disk/cdkf.sqlite");
  storage::OpenOptions o;
  o.auto_checkpoint = false;
  Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(path, o);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  TrackingService svc(std::make_unique<storage::SqliteRunStore>(std::move(*store)), "test");
  const int64_t run = *svc.BeginRun(Spec(preset));
  SubmitRange(svc, run, 0, 0, 24, 8);
  FillDisk(tmp.File("disk"));
  const std::vector<FrameInput> batch3(SampleInputs().begin() + 24, SampleInputs().begin() + 32);
  Result<BatchAck> refused = SubmitFrames(svc, run, 3, batch3);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("database or disk is full"), std::string::npos)
      << refused.status().ToString();
  // Stored: still running (the failed status was refused too).
  auto stored_status = [&] {
    sqlite3* db = nullptr;
    EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db, "SELECT status, ifnull(evaluation_json, '') FROM runs", -1,
                                 &st, nullptr),
              SQLITE_OK);
    std::string out;
    if (sqlite3_step(st) == SQLITE_ROW) {
      out = std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0))) + " " +
            reinterpret_cast<const char*>(sqlite3_column_text(st, 1));
    }
    sqlite3_finalize(st);
    sqlite3_close(db);
    return out;
  };
  ASSERT_EQ(stored_status(), "running ") << "the disk took the failed status: nothing to test";
  // Reported: failed, with the error, in every query.
  EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kFailed);
  EXPECT_EQ(svc.GetRun(run)->frames, 24);
  EXPECT_NE(svc.GetEvaluation(run)->find("database or disk is full"), std::string::npos);
  ASSERT_EQ(svc.ListRuns("", "", storage::RunStatus::kFailed)->size(), 1u);
  EXPECT_TRUE(svc.ListRuns("", "", storage::RunStatus::kRunning)->empty());
  EXPECT_FALSE(svc.EndRun(run).ok());
  EXPECT_EQ(svc.RecordPendingFailures(), 1);  // still no room
  Result<ResumePoint> early = svc.ResumeRun(run);
  ASSERT_FALSE(early.ok());
  EXPECT_NE(early.status().message().find("store its failed status first"), std::string::npos)
      << early.status().ToString();
  // Room again: the status is stored, then the run resumes.
  std::filesystem::remove(tmp.File("disk/filler"));
  EXPECT_EQ(svc.RecordPendingFailures(), 0);
  const std::string stored = stored_status();
  EXPECT_EQ(stored.rfind("failed ", 0), 0u) << stored;
  EXPECT_NE(stored.find("database or disk is full"), std::string::npos) << stored;
  Result<ResumePoint> p = svc.ResumeRun(run);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->next_batch, 3);
  SubmitRange(svc, run, 3, 24, SampleInputs().size(), 8);
  Result<std::string> evaluation = svc.EndRun(run);
  ASSERT_TRUE(evaluation.ok()) << evaluation.status().ToString();
  EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kComplete);
  const Outcome got = Collect(path, run, *evaluation);
  EXPECT_EQ(got.evaluation, expected.evaluation);
  EXPECT_EQ(got.tracks, expected.tracks);
  EXPECT_EQ(got.frames, expected.frames);
}

// The DDS front end tracks a run's next batch while the previous one commits (TrackBatch /
// CommitTracked, EvaluateEnd / FinishEnd): the run equals an uninterrupted one, a resend is
// acknowledged only after the batches before it commit, and a commit that fails fails the
// batches already tracked behind it.
TEST_P(ResumeTest, PipelinedHalvesGiveTheSameRunAndFailWhatFollowsAFailedCommit) {
  const std::string preset = GetParam();
  const Outcome expected = Uninterrupted(preset);
  const std::vector<FrameInput>& in = SampleInputs();
  auto batch_of = [&](int64_t b) {
    return std::vector<FrameInput>(in.begin() + b * 8, in.begin() + (b + 1) * 8);
  };
  const int64_t batches = static_cast<int64_t>(in.size()) / 8;
  {
    Harness h;
    TrackingService svc = h.Open();
    const int64_t run = *svc.BeginRun(Spec(preset));
    std::optional<TrackedBatch> in_hand;  // tracked, not yet committed
    for (int64_t b = 0; b < batches; ++b) {
      Result<TrackedBatch> t = TrackFrames(svc, run, b, batch_of(b));
      ASSERT_TRUE(t.ok()) << t.status().ToString();
      if (b == 3) {  // a resend of batch 2 while batch 2 is still in hand
        Result<TrackedBatch> again = TrackFrames(svc, run, 2, batch_of(2));
        ASSERT_TRUE(again.ok());
        EXPECT_TRUE(again->resend);
        ASSERT_TRUE(in_hand.has_value());
        Result<BatchAck> first = svc.CommitTracked(std::move(*in_hand));
        ASSERT_TRUE(first.ok()) << first.status().ToString();
        EXPECT_FALSE(first->duplicate);
        Result<BatchAck> dup = svc.CommitTracked(std::move(*again));
        ASSERT_TRUE(dup.ok());
        EXPECT_TRUE(dup->duplicate);
        EXPECT_EQ(dup->frames_committed, 24);
        in_hand.reset();
      }
      if (in_hand) {
        ASSERT_TRUE(svc.CommitTracked(std::move(*in_hand)).ok());
      }
      in_hand = std::move(*t);
    }
    Result<TrackingService::Ending> ending = svc.EvaluateEnd(run);  // the last batch in hand
    ASSERT_TRUE(ending.ok()) << ending.status().ToString();
    ASSERT_TRUE(svc.CommitTracked(std::move(*in_hand)).ok());
    Result<std::string> evaluation = svc.FinishEnd(std::move(*ending));
    ASSERT_TRUE(evaluation.ok()) << evaluation.status().ToString();
    const Outcome got = Collect(h.path, run, *evaluation);
    EXPECT_EQ(got.evaluation, expected.evaluation);
    EXPECT_EQ(got.tracks, expected.tracks);
    EXPECT_EQ(got.frames, expected.frames);
  }
  {
    Harness h;
    TrackingService svc = h.Open(RoomForHalfTheRun(preset));  // room for part of the run only
    const int64_t run = *svc.BeginRun(Spec(preset));
    std::deque<TrackedBatch> in_hand;  // two batches tracked ahead of the commits
    int64_t acknowledged = 0;
    Status failure;
    for (int64_t b = 0; b < batches && failure.ok(); ++b) {
      Result<TrackedBatch> t = TrackFrames(svc, run, b, batch_of(b));
      ASSERT_TRUE(t.ok()) << t.status().ToString();
      in_hand.push_back(std::move(*t));
      if (in_hand.size() < 3) continue;
      Result<BatchAck> ack = svc.CommitTracked(std::move(in_hand.front()));
      in_hand.pop_front();
      if (ack.ok()) {
        acknowledged = ack->frames_committed;
      } else {
        failure = ack.status();
      }
    }
    ASSERT_FALSE(failure.ok()) << "the database never filled";
    EXPECT_NE(failure.message().find("database or disk is full"), std::string::npos);
    ASSERT_EQ(in_hand.size(), 2u);
    for (TrackedBatch& t : in_hand) {
      Result<BatchAck> ack = svc.CommitTracked(std::move(t));
      ASSERT_FALSE(ack.ok());
      EXPECT_NE(ack.status().message().find("the run has failed"), std::string::npos);
      // The refusal carries the cause: a client may see it before the failed batch's answer.
      EXPECT_NE(ack.status().message().find("database or disk is full"), std::string::npos)
          << ack.status().ToString();
    }
    EXPECT_FALSE(TrackFrames(svc, run, batches - 1, batch_of(batches - 1)).ok());
    EXPECT_EQ(svc.GetRun(run)->frames, acknowledged);
    EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kFailed);
    Result<TrackingService::Ending> ending = svc.EvaluateEnd(run);
    if (ending.ok()) {
      EXPECT_FALSE(svc.FinishEnd(std::move(*ending)).ok());
    }
    EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kFailed);
  }
  {
    Harness h;
    TrackingService svc = h.Open();
    const int64_t run = *svc.BeginRun(Spec(preset));
    Result<TrackedBatch> t = TrackFrames(svc, run, 0, batch_of(0));
    ASSERT_TRUE(t.ok());
    ASSERT_TRUE(svc.AbortRun(run, "stopped by the operator").ok());
    Result<BatchAck> ack = svc.CommitTracked(std::move(*t));
    ASSERT_FALSE(ack.ok());
    EXPECT_NE(ack.status().message().find("the run has ended"), std::string::npos);
    EXPECT_EQ(svc.GetRun(run)->frames, 0);
    EXPECT_NE(svc.GetEvaluation(run)->find("stopped by the operator"), std::string::npos);
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, ResumeTest, ::testing::Values("cdkf", "ab3dmot"));

// A late agent's boxes keep their age through the store: the replay after a crash compensates
// them as the first pass did, and the resumed run equals an uninterrupted one.
TEST(LateAgentResumeTest, AResumedRunOfALateAgentEqualsAnUninterruptedOne) {
  const std::vector<FrameInput>& late = LateInputs();
  Harness whole;
  int64_t run = 0;
  std::string expected_evaluation;
  {
    TrackingService svc = whole.Open();
    run = *svc.BeginRun(Spec("cdkf"));
    SubmitRange(svc, run, 0, 0, late.size(), 16, late);
    expected_evaluation = *svc.EndRun(run);
  }
  const Outcome expected = Collect(whole.path, run, expected_evaluation);
  Harness h;
  {
    TrackingService svc = h.Open();
    run = *svc.BeginRun(Spec("cdkf"));
    SubmitRange(svc, run, 0, 0, 56, 8, late);
  }  // the server dies mid-sequence 0001
  std::string evaluation;
  {
    TrackingService svc = h.Open();
    Result<ResumePoint> p = svc.ResumeRun(run);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    EXPECT_TRUE(p->replayed);
    SubmitRange(svc, run, p->next_batch, 56, late.size(), 16, late);
    evaluation = *svc.EndRun(run);
  }
  const Outcome got = Collect(h.path, run, evaluation);
  EXPECT_EQ(got.evaluation, expected.evaluation);
  EXPECT_EQ(got.tracks, expected.tracks);
  EXPECT_EQ(got.frames, expected.frames);
  // The same boxes without their ages track otherwise: the ages reached the tracker.
  std::vector<FrameInput> unaged = late;
  for (FrameInput& f : unaged) f.agents[1].age = 0;
  Harness in_time;
  TrackingService svc = in_time.Open();
  const int64_t plain = *svc.BeginRun(Spec("cdkf"));
  SubmitRange(svc, plain, 0, 0, unaged.size(), 16, unaged);
  EXPECT_NE(Collect(in_time.path, plain, *svc.EndRun(plain)).tracks, expected.tracks);
}

TEST(ResumeRefusalTest, UnknownCompleteAndTamperedRunsAreRefusedClearly) {
  Harness h;
  int64_t done = 0, tampered = 0;
  {
    TrackingService svc = h.Open();
    done = *svc.BeginRun(Spec("cdkf"));
    SubmitRange(svc, done, 0, 0, 20, 10);
    ASSERT_TRUE(svc.EndRun(done).ok());
    tampered = *svc.BeginRun(Spec("cdkf"));
    SubmitRange(svc, tampered, 0, 0, 20, 10);
  }
  {  // someone edits a stored track: frame 3's x, in its block, encoded again
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(h.path.c_str(), &db), SQLITE_OK);
    sqlite3_stmt* st = nullptr;
    const std::string select = "SELECT rowid, sequence, data FROM track_blocks WHERE run_id = " +
                               std::to_string(tampered) +
                               " AND first_frame <= 3 AND last_frame >= 3";
    ASSERT_EQ(sqlite3_prepare_v2(db, select.c_str(), -1, &st, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
    const int64_t rowid = sqlite3_column_int64(st, 0);
    const std::string seq(reinterpret_cast<const char*>(sqlite3_column_text(st, 1)));
    const std::string data(static_cast<const char*>(sqlite3_column_blob(st, 2)),
                           static_cast<size_t>(sqlite3_column_bytes(st, 2)));
    sqlite3_finalize(st);
    std::vector<storage::TrackRow> rows = *storage::DecodeTrackBlock(data, seq, "test");
    std::vector<const storage::TrackRow*> edited;
    for (storage::TrackRow& t : rows) {
      if (t.frame == 3) t.box.x += 1;
      edited.push_back(&t);
    }
    const std::string block = storage::EncodeTrackBlock(edited);
    ASSERT_EQ(sqlite3_prepare_v2(db, "UPDATE track_blocks SET data = ?1 WHERE rowid = ?2", -1, &st,
                                 nullptr),
              SQLITE_OK);
    sqlite3_bind_blob(st, 1, block.data(), static_cast<int>(block.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int64(st, 2, rowid);
    ASSERT_EQ(sqlite3_step(st), SQLITE_DONE);
    sqlite3_finalize(st);
    ASSERT_GT(sqlite3_changes(db), 0);
    sqlite3_close(db);
  }
  TrackingService svc = h.Open();
  Result<ResumePoint> p = svc.ResumeRun(999);
  EXPECT_EQ(p.status().code(), Status::Code::kNotFound);
  p = svc.ResumeRun(done);
  EXPECT_EQ(p.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(p.status().message().find("complete"), std::string::npos) << p.status().ToString();
  p = svc.ResumeRun(tampered);
  EXPECT_EQ(p.status().code(), Status::Code::kCorruption);
  EXPECT_NE(p.status().message().find("does not reproduce its stored tracks"), std::string::npos)
      << p.status().ToString();
  EXPECT_EQ(svc.GetRun(tampered)->status, storage::RunStatus::kInterrupted);  // left as it was
  EXPECT_TRUE(svc.ActiveRuns().empty());
}

TEST(AbortStoppedRunTest, AnInterruptedRunIsAbortedWithoutAReplayAndOnlyOnce) {
  Harness h;
  int64_t run = 0, done = 0, owned = 0;
  Caller alice;
  alice.client_id = "alice-participant";
  {
    TrackingService svc = h.Open();
    run = *svc.BeginRun(Spec("cdkf"));
    SubmitRange(svc, run, 0, 0, 20, 10);
    done = *svc.BeginRun(Spec("cdkf"));
    SubmitRange(svc, done, 0, 0, 10, 10);
    ASSERT_TRUE(svc.EndRun(done).ok());
    Result<BegunRun> begun = svc.BeginRun(Spec("cdkf"), alice);
    ASSERT_TRUE(begun.ok()) << begun.status().ToString();
    owned = begun->run;
  }  // the server dies: both open runs are interrupted on the next open
  TrackingService svc = h.Open();
  ASSERT_EQ(svc.GetRun(run)->status, storage::RunStatus::kInterrupted);
  ASSERT_TRUE(svc.AbortRun(run, "not needed any more").ok());
  EXPECT_TRUE(svc.ActiveRuns().empty()) << "aborted in the store, not replayed";
  EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kFailed);
  EXPECT_EQ(svc.GetRun(run)->frames, 20);
  EXPECT_EQ(*svc.GetEvaluation(run), R"({"aborted":"not needed any more"})");
  Status again = svc.AbortRun(run, "twice");
  EXPECT_EQ(again.code(), Status::Code::kInvalidArgument);
  EXPECT_NE(
      again.message().find("abort run " + std::to_string(run) + ": the run was aborted already"),
      std::string::npos)
      << again.ToString();
  Status complete = svc.AbortRun(done, "too late");
  EXPECT_NE(complete.message().find("the run is complete; there is nothing to abort"),
            std::string::npos)
      << complete.ToString();
  EXPECT_EQ(svc.AbortRun(999, "none").code(), Status::Code::kNotFound);
  // Another client may not abort a run that is not its own without the credential.
  Caller bob;
  bob.client_id = "bob-participant";
  Status refused = svc.AbortRun(owned, "mine now", bob);
  EXPECT_NE(refused.message().find("belongs to another client"), std::string::npos)
      << refused.ToString();
  EXPECT_EQ(svc.GetRun(owned)->status, storage::RunStatus::kInterrupted);
  EXPECT_TRUE(svc.AbortRun(owned, "done with it", alice).ok());
}

}  // namespace
}  // namespace cdkf::server
