// The tracking service over a real SQLite file: a run through the service gives exactly the
// offline pipeline's tracks and evaluation; resends do not duplicate; bad input is refused with
// a clear error; runs proceed in parallel.
#include "cdkf/server/tracking_service.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <thread>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "cdkf/storage/track_codec.h"
#include "server/submit_frames.h"
#include "test_env.h"

namespace cdkf::server {
namespace {

struct Sample {
  std::vector<dataset::SeqmapEntry> seqmap;
  std::vector<tracker::AgentFrames> frames;               // per sequence
  std::vector<std::vector<eval::TrackingObject>> labels;  // per sequence
};

const Sample& LoadSample() {
  static const Sample s = [] {
    Sample s;
    const std::string dir = CDKF_SAMPLE_DIR;
    s.seqmap = *dataset::ReadSeqmap(dir + "/seqmap.txt");
    for (const auto& e : s.seqmap) {
      s.frames.push_back(
          *dataset::ReadAgentFrames({dir + "/detection/ego", dir + "/detection/1"}, e));
      s.labels.push_back(*dataset::ReadTrackingFile(dir + "/label/" + e.name + ".txt",
                                                    dataset::TrackingFileKind::kLabels));
    }
    return s;
  }();
  return s;
}

// All frames of the sample as service input, with ground truth.
std::vector<FrameInput> Inputs(const Sample& s) {
  std::vector<FrameInput> out;
  for (size_t q = 0; q < s.seqmap.size(); ++q) {
    for (int f = 0; f < s.seqmap[q].num_frames(); ++f) {
      FrameInput in;
      in.sequence = s.seqmap[q].name;
      in.frame = s.seqmap[q].first + f;
      in.agents.resize(2);
      in.agents[0].detections = s.frames[q][0][f];
      in.agents[1].detections = s.frames[q][1][f];
      in.has_ground_truth = true;
      for (const auto& o : s.labels[q])
        if (o.frame == in.frame) in.ground_truth.push_back(o);
      out.push_back(std::move(in));
    }
  }
  return out;
}

TrackingService MakeService(const testing::TempDir& tmp, const ServiceLimits& limits = {}) {
  Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(tmp.File("cdkf.sqlite"));
  EXPECT_TRUE(store.ok()) << store.status().ToString();
  return TrackingService(std::make_unique<storage::SqliteRunStore>(std::move(*store)), "test",
                         limits);
}

RunSpec Ab3dmotRun(const std::string& name) {
  RunSpec spec;
  spec.name = name;
  spec.preset = "ab3dmot";
  return spec;
}

int64_t Submit(TrackingService& svc, int64_t run, const std::vector<FrameInput>& in,
               size_t batch_size) {
  int64_t batch = 0;
  for (size_t i = 0; i < in.size(); i += batch_size, ++batch) {
    const std::vector<FrameInput> b(in.begin() + i,
                                    in.begin() + std::min(in.size(), i + batch_size));
    Result<BatchAck> ack = SubmitFrames(svc, run, batch, b);
    EXPECT_TRUE(ack.ok()) << ack.status().ToString();
    EXPECT_FALSE(ack->duplicate);
  }
  return batch;
}

TEST(TrackingServiceTest, RunThroughTheServiceEqualsOfflineTracking) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  RunSpec spec;
  spec.name = "sample-cdkf";
  spec.preset = "cdkf";
  Result<int64_t> run = svc.BeginRun(spec);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  const Sample& s = LoadSample();
  Submit(svc, *run, Inputs(s), 7);
  Result<std::string> evaluation = svc.EndRun(*run);
  ASSERT_TRUE(evaluation.ok()) << evaluation.status().ToString();

  // Offline: the same preset through TrackSequence, ids carried across sequences.
  const tracker::CdkfParams params = *dataset::PresetByName("cdkf");
  int next_id = 1;
  std::vector<eval::SequenceData> offline;
  for (size_t q = 0; q < s.seqmap.size(); ++q) {
    const auto outputs = tracker::TrackSequence(params, s.frames[q], &next_id);
    Result<std::vector<storage::TrackRow>> stored = svc.GetTracks(*run, s.seqmap[q].name);
    ASSERT_TRUE(stored.ok());
    std::vector<storage::TrackRow> expected;
    eval::SequenceData sd{s.seqmap[q].name, s.seqmap[q].num_frames(), s.labels[q], {}};
    std::string text;  // what cdkf track writes; cdkf eval reads it back
    for (size_t f = 0; f < outputs.size(); ++f)
      for (const auto& t : outputs[f]) {
        expected.push_back({s.seqmap[q].name, static_cast<int>(f), t.id, t.box, t.info.score});
        text += dataset::FormatResultLine(static_cast<int>(f), t);
      }
    ASSERT_TRUE(dataset::WriteTextFile(tmp.File("offline.txt"), text).ok());
    sd.results =
        *dataset::ReadTrackingFile(tmp.File("offline.txt"), dataset::TrackingFileKind::kResults);
    // Stored in the tracker's output order, frame by frame: what cdkf track writes.
    ASSERT_EQ(stored->size(), expected.size()) << s.seqmap[q].name;
    for (size_t i = 0; i < expected.size(); ++i) {
      EXPECT_EQ((*stored)[i].track_id, expected[i].track_id);
      // At the result files' precision (storage/track_codec.h): as cdkf track writes them.
      EXPECT_EQ((*stored)[i].box, storage::StoredTrack(expected[i]).box);
    }
    offline.push_back(sd);
  }
  eval::EvalOptions opt;
  opt.protocol = eval::Protocol::k3d;
  const eval::EvalSummary want = *eval::EvaluateTracking(offline, opt);
  const nlohmann::json got = nlohmann::json::parse(*evaluation);
  nlohmann::json want_json = dataset::SummaryToJson(want, false);
  eval::TrackEvalOptions trackeval;  // HOTA and identity beside AB3DMOT's metrics
  trackeval.clear = false;
  want_json.update(dataset::TrackEvalToJson(eval::EvaluateTrackEval(offline, trackeval)->overall,
                                            true, true, false));
  EXPECT_EQ(got["overall"]["3d"], want_json);
  EXPECT_EQ(got["per_sequence"].size(), s.seqmap.size());
  EXPECT_EQ(svc.GetRun(*run)->status, storage::RunStatus::kComplete);
  EXPECT_EQ(*svc.GetEvaluation(*run), *evaluation);
}

// Frames without ground truth are tracked but not evaluated: a run without any is "not
// evaluated" (never an all-zero evaluation), and a sequence without any is left out of the
// evaluation and named.
TEST(TrackingServiceTest, WhatHasNoGroundTruthIsNotEvaluated) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  const Sample& s = LoadSample();
  const std::vector<FrameInput> all = Inputs(s);
  const std::string last = s.seqmap.back().name;
  std::vector<FrameInput> unlabelled_last = all, none = all, first_two;
  for (FrameInput& f : unlabelled_last) {
    if (f.sequence == last) {
      f.has_ground_truth = false;
      f.ground_truth.clear();
    }
  }
  for (FrameInput& f : none) {
    f.has_ground_truth = false;
    f.ground_truth.clear();
  }
  for (const FrameInput& f : all)
    if (f.sequence != last) first_two.push_back(f);
  auto evaluate = [&](const std::vector<FrameInput>& in) {
    const int64_t run = *svc.BeginRun(Ab3dmotRun("labels"));
    Submit(svc, run, in, 16);
    Result<std::string> e = svc.EndRun(run);
    EXPECT_TRUE(e.ok()) << e.status().ToString();
    return nlohmann::json::parse(e.ok() ? *e : "{}");
  };
  const nlohmann::json partial = evaluate(unlabelled_last);
  const nlohmann::json reference = evaluate(first_two);
  EXPECT_EQ(partial["evaluated"], true);
  EXPECT_EQ(partial["overall"], reference["overall"]);
  EXPECT_EQ(partial["per_sequence"].size(), s.seqmap.size() - 1);
  EXPECT_FALSE(partial["per_sequence"].contains(last));
  EXPECT_EQ(partial["not_evaluated_sequences"], nlohmann::json::array({last}));
  EXPECT_FALSE(reference.contains("not_evaluated_sequences"));

  const nlohmann::json unevaluated = evaluate(none);
  EXPECT_EQ(unevaluated["evaluated"], false);
  EXPECT_NE(unevaluated["not_evaluated"].get<std::string>().find("no frame of the run has ground "
                                                                 "truth"),
            std::string::npos);
  EXPECT_TRUE(unevaluated["overall"].empty()) << "no metrics, not zeros";
  EXPECT_EQ(unevaluated["not_evaluated_sequences"].size(), s.seqmap.size());
}

TEST(TrackingServiceTest, ResentBatchIsAcknowledgedWithoutTrackingItTwice) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  RunSpec spec;
  spec.name = "resend";
  const int64_t run = *svc.BeginRun(spec);
  const std::vector<FrameInput> in = Inputs(LoadSample());
  const std::vector<FrameInput> b0(in.begin(), in.begin() + 10),
      b1(in.begin() + 10, in.begin() + 20);
  ASSERT_TRUE(SubmitFrames(svc, run, 0, b0).ok());
  Result<BatchAck> again = SubmitFrames(svc, run, 0, b0);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->duplicate);
  EXPECT_EQ(again->frames_committed, 10);
  Result<BatchAck> next = SubmitFrames(svc, run, 1, b1);
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(next->frames_committed, 20);
  // A batch from the future is refused, naming the expected one.
  Result<BatchAck> future = SubmitFrames(svc, run, 5, b1);
  ASSERT_FALSE(future.ok());
  EXPECT_NE(future.status().message().find("expected batch 2"), std::string::npos);
}

TEST(TrackingServiceTest, BadInputIsRefusedAndTheRunGoesOn) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  RunSpec spec;
  spec.name = "bad";
  spec.config_json = R"({"preset": "cdkf", "tracker": {"max_agee": 3}})";
  Result<int64_t> r = svc.BeginRun(spec);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("tracker.max_agee"), std::string::npos)
      << r.status().message();
  spec.config_json.clear();
  spec.protocol = "2d";
  EXPECT_FALSE(svc.BeginRun(spec).ok());
  spec.protocol = "3d";
  const int64_t run = *svc.BeginRun(spec);
  std::vector<FrameInput> in = Inputs(LoadSample());
  in.resize(3);
  in[1].agents[0].detections.push_back({});  // a zero-size box
  Result<BatchAck> ack = SubmitFrames(svc, run, 0, in);
  ASSERT_FALSE(ack.ok());
  EXPECT_NE(ack.status().message().find("frames[1].agents[0].detections["), std::string::npos)
      << ack.status().message();
  EXPECT_NE(ack.status().message().find("'l'"), std::string::npos) << ack.status().message();
  in[1].agents[0].detections.pop_back();
  EXPECT_TRUE(SubmitFrames(svc, run, 0, in).ok()) << "nothing of the refused batch was kept";
  EXPECT_FALSE(SubmitFrames(svc, 999, 0, in).ok());
}

TEST(TrackingServiceTest, ParallelRunsGiveTheSameResultsAsOneAtATime) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  const std::vector<FrameInput> in = Inputs(LoadSample());
  std::vector<int64_t> runs;
  for (const char* preset : {"ab3dmot", "cdkf", "graph-dbscan"}) {
    RunSpec spec;
    spec.name = std::string("par-") + preset;
    spec.preset = preset;
    runs.push_back(*svc.BeginRun(spec));
  }
  std::vector<std::thread> threads;
  for (int64_t run : runs) threads.emplace_back([&, run] { Submit(svc, run, in, 16); });
  for (auto& t : threads) t.join();
  EXPECT_EQ(svc.ActiveRuns().size(), 3u);
  for (size_t k = 0; k < runs.size(); ++k) {
    RunSpec spec;
    spec.name = "seq";
    spec.preset = svc.GetRun(runs[k])->info.preset;
    const int64_t solo = *svc.BeginRun(spec);
    Submit(svc, solo, in, 16);
    for (const auto& e : LoadSample().seqmap)
      EXPECT_EQ(*svc.GetTracks(runs[k], e.name), *svc.GetTracks(solo, e.name)) << spec.preset;
  }
}

// The input policy: each bad batch is refused whole with the field and the value named, the run
// stays usable, and other runs are untouched.
TEST(TrackingServiceTest, InputPolicyNamesTheFieldAndKeepsTheRunUsable) {
  testing::TempDir tmp;
  ServiceLimits limits;
  limits.max_agents_per_frame = 2;
  limits.max_boxes_per_frame = 40;
  limits.max_frames_per_batch = 8;
  limits.max_runs_in_flight = 2;
  TrackingService svc = MakeService(tmp, limits);
  const RunSpec spec = Ab3dmotRun("policy");
  const int64_t run = *svc.BeginRun(spec);
  const int64_t other = *svc.BeginRun(spec);
  Result<int64_t> third = svc.BeginRun(spec);
  ASSERT_FALSE(third.ok());
  EXPECT_NE(third.status().message().find("limit is 2"), std::string::npos);

  const std::vector<FrameInput> in = Inputs(LoadSample());
  auto frames = [&](size_t first, size_t n) {
    return std::vector<FrameInput>(in.begin() + first, in.begin() + first + n);
  };
  auto refused = [&](std::vector<FrameInput> b, const std::string& expect) {
    Result<BatchAck> ack = SubmitFrames(svc, run, 0, b);
    ASSERT_FALSE(ack.ok()) << expect;
    EXPECT_NE(ack.status().message().find(expect), std::string::npos) << ack.status().message();
  };
  std::vector<FrameInput> b = frames(0, 4);
  b[2].agents[1].detections[0].score = 1.5;
  refused(b, "frames[2].agents[1].detections[0].score: 1.500000 is outside [0, 1]");
  b = frames(0, 4);
  b[3].frame = 5;  // a gap
  refused(b, "frames[3].frame: 5 follows frame 2");
  b = frames(0, 4);
  b[2].frame = 1;  // a duplicate
  refused(b, "frames[2].frame: 1 follows frame 1");
  refused(frames(0, 9), "9 frames, the limit is 8");
  b = frames(0, 2);
  b[1].agents.push_back(b[1].agents[0]);
  refused(b, "frames[1].agents: 3 agents, the limit is 2");
  b = frames(0, 2);
  b[0].agents[0].detections.resize(41, b[0].agents[0].detections.front());
  refused(b, "detections, the limit is 40");
  b = frames(0, 2);
  b[0].agents[0].ego_T_agent.yaw = std::nan("");
  refused(b, "frames[0].agents[0].ego_T_agent: not finite");

  // The run is still usable: the corrected batch 0 goes through, and so does the other run.
  ASSERT_TRUE(SubmitFrames(svc, run, 0, frames(0, 4)).ok());
  ASSERT_TRUE(SubmitFrames(svc, other, 0, frames(0, 8)).ok());
  // A sequence that already ended cannot come back.
  const int first_of_0001 = 40;  // data/sample: 3 sequences of 40 frames
  ASSERT_EQ(in[first_of_0001].sequence, "0001");
  ASSERT_TRUE(SubmitFrames(svc, run, 1, frames(first_of_0001, 2)).ok());
  b = frames(4, 2);  // back to 0000
  Result<BatchAck> back = SubmitFrames(svc, run, 2, b);
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.status().message().find("'0000' already ended"), std::string::npos)
      << back.status().message();
  EXPECT_EQ(svc.GetRun(run)->frames, 6);
  EXPECT_EQ(svc.GetRun(other)->frames, 8);
}

// What a run's evaluation costs is bounded: the boxes it holds, and its time. A refused batch or
// EndRun leaves the run running.
TEST(TrackingServiceTest, TheEvaluationsMemoryAndTimeAreBounded) {
  const std::vector<FrameInput> in = Inputs(LoadSample());
  auto boxes_of = [](const FrameInput& f) {
    int64_t n = static_cast<int64_t>(f.ground_truth.size());
    for (const auto& a : f.agents) n += static_cast<int64_t>(a.detections.size());
    return n;
  };
  int64_t boxes = 0;  // of the first 8 frames
  for (size_t i = 0; i < 8; ++i) boxes += boxes_of(in[i]);
  testing::TempDir tmp;
  ServiceLimits limits;
  limits.max_boxes_per_run = boxes;
  limits.max_evaluation_time = std::chrono::milliseconds(0);
  TrackingService svc = MakeService(tmp, limits);
  const int64_t run = *svc.BeginRun(Ab3dmotRun("bounded"));
  ASSERT_TRUE(SubmitFrames(svc, run, 0, std::vector<FrameInput>(in.begin(), in.begin() + 8)).ok());
  Result<BatchAck> past =
      SubmitFrames(svc, run, 1, std::vector<FrameInput>(in.begin() + 8, in.begin() + 9));
  ASSERT_FALSE(past.ok());
  const std::string would = std::to_string(boxes + boxes_of(in[8]));
  EXPECT_NE(past.status().message().find("the run would hold " + would), std::string::npos)
      << past.status().message();
  EXPECT_NE(past.status().message().find("the limit is " + std::to_string(boxes)),
            std::string::npos);
  Result<std::string> end = svc.EndRun(run, Caller::Local());
  ASSERT_FALSE(end.ok());
  EXPECT_NE(end.status().message().find("the evaluation passed its time limit of 0 s"),
            std::string::npos)
      << end.status().message();
  EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kRunning);
  EXPECT_TRUE(svc.AbortRun(run, "too slow", Caller::Local()).ok());
}

TEST(TrackingServiceTest, AnAbandonedRunIsFailedAndFreed) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  RunSpec spec;
  spec.name = "abandoned";
  const int64_t run = *svc.BeginRun(spec);
  const int64_t busy = *svc.BeginRun(spec);
  const std::vector<FrameInput> in = Inputs(LoadSample());
  ASSERT_TRUE(SubmitFrames(svc, run, 0, std::vector<FrameInput>(in.begin(), in.begin() + 5)).ok());
  EXPECT_TRUE(svc.AbandonIdleRuns(std::chrono::seconds(60)).empty()) << "not idle yet";
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  ASSERT_TRUE(SubmitFrames(svc, busy, 0, std::vector<FrameInput>(in.begin(), in.begin() + 5)).ok());
  const std::vector<int64_t> gone = svc.AbandonIdleRuns(std::chrono::milliseconds(100));
  EXPECT_EQ(gone, std::vector<int64_t>{run});
  EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kFailed);
  EXPECT_NE(svc.GetEvaluation(run)->find("abandoned"), std::string::npos);
  EXPECT_EQ(svc.ActiveRuns(), std::vector<int64_t>{busy});
  EXPECT_EQ(svc.GetRun(run)->frames, 5) << "what was acknowledged stays";
  EXPECT_FALSE(
      SubmitFrames(svc, run, 1, std::vector<FrameInput>(in.begin() + 5, in.begin() + 8)).ok());
}

// The run's states: an ending run (EndRun evaluated it) takes no new batch but still acknowledges
// a resend; a completed run is gone from the service; an aborted run refuses what was in flight.
TEST(TrackingServiceTest, AnEndingRunTakesNoNewBatch) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  RunSpec spec;
  spec.name = "ending";
  const int64_t run = *svc.BeginRun(spec);
  const std::vector<FrameInput> in = Inputs(LoadSample());
  ASSERT_TRUE(SubmitFrames(svc, run, 0, std::vector<FrameInput>(in.begin(), in.begin() + 4)).ok());
  Result<TrackingService::Ending> ending = svc.EvaluateEnd(run);
  ASSERT_TRUE(ending.ok()) << ending.status().ToString();
  Result<BatchAck> late =
      SubmitFrames(svc, run, 1, std::vector<FrameInput>(in.begin() + 4, in.begin() + 6));
  ASSERT_FALSE(late.ok());
  EXPECT_NE(late.status().message().find("the run is ending"), std::string::npos)
      << late.status().message();
  Result<BatchAck> resend =
      SubmitFrames(svc, run, 0, std::vector<FrameInput>(in.begin(), in.begin() + 4));
  ASSERT_TRUE(resend.ok()) << resend.status().ToString();
  EXPECT_TRUE(resend->duplicate);
  ASSERT_TRUE(svc.FinishEnd(std::move(*ending)).ok());
  EXPECT_EQ(svc.GetRun(run)->status, storage::RunStatus::kComplete);
  EXPECT_EQ(svc.GetRun(run)->frames, 4);
  EXPECT_TRUE(svc.ActiveRuns().empty());

  const int64_t aborted = *svc.BeginRun(spec);
  Result<ValidFrames> frames = ValidateFrames(std::vector<FrameInput>(in.begin(), in.begin() + 2));
  ASSERT_TRUE(frames.ok());
  Result<TrackedBatch> tracked = svc.TrackBatch(aborted, 0, *frames);
  ASSERT_TRUE(tracked.ok());
  ASSERT_TRUE(svc.AbortRun(aborted, "stop").ok());
  Result<BatchAck> after = svc.CommitTracked(std::move(*tracked));
  ASSERT_FALSE(after.ok());
  EXPECT_NE(after.status().message().find("the run has ended"), std::string::npos);
  EXPECT_EQ(svc.GetRun(aborted)->frames, 0);
}

TEST(TrackingServiceTest, AClientConfigCannotMakeTheServerOpenFiles) {
  testing::TempDir tmp;
  TrackingService svc = MakeService(tmp);
  RunSpec spec;
  spec.name = "weights-from-a-client";
  for (const char* weights : {"\"/dev/zero\"", "\"/etc/passwd\"", "7"}) {
    spec.config_json =
        std::string(R"({"preset": "cdkf", "tracker": {"motion": "learned", "weights": )") +
        weights + "}}";
    Result<int64_t> run = svc.BeginRun(spec);
    ASSERT_FALSE(run.ok()) << weights;
    EXPECT_EQ(run.status().code(), Status::Code::kInvalidArgument);
    EXPECT_NE(run.status().message().find("tracker.weights"), std::string::npos)
        << run.status().ToString();
  }
  spec.config_json =
      R"({"preset": "cdkf", "tracker": {"motion": "learned", "weights": "builtin"}})";
  EXPECT_TRUE(svc.BeginRun(spec).ok());
  EXPECT_EQ(svc.ListRuns()->size(), 1u);
}

TEST(CountFrameTest, CountsMatchesMissesFalseAlarmsAndSwitches) {
  auto gt = [](int id, double x) {
    eval::TrackingObject o;
    o.track_id = id;
    o.type = "car";
    o.box = Box3D{x, -1, 0, 4, 2, 1.5, 0};
    return o;
  };
  auto trk = [](int id, double x) {
    tracker::TrackOutput t;
    t.id = id;
    t.box = Box3D{x, -1, 0, 4, 2, 1.5, 0};
    return t;
  };
  std::map<int, int> last;
  FrameCounts c = CountFrame({trk(7, 0.1), trk(8, 50)}, {gt(1, 0), gt(2, 20)}, 0.25, &last);
  EXPECT_EQ(c.tp, 1);
  EXPECT_EQ(c.fp, 1);
  EXPECT_EQ(c.fn, 1);
  EXPECT_EQ(c.ids, 0);
  c = CountFrame({trk(9, 0.2)}, {gt(1, 0)}, 0.25, &last);  // gt 1 now matched to track 9
  EXPECT_EQ(c.ids, 1);
}

}  // namespace
}  // namespace cdkf::server
