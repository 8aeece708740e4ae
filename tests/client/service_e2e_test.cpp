// cdkf-server's DDS front end and the cdkf service commands end to end, over real Cyclone DDS on
// loopback and a SQLite file in a temp dir: a submitted run equals offline tracking, the queries
// answer, and without a server the client exits with code 3.
#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cdkf/dataset/config.h"
#include "cdkf/dataset/eval_json.h"
#include "cdkf/dataset/kitti_io.h"
#include "cdkf/support/in_process_server.h"
#include "cdkf/support/process.h"
#include "commands.h"
#include "rpc.h"
#include "server/submit_frames.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

std::string Partition(const char* test) {
  return std::string("cdkf-e2e-") + test + "-" + std::to_string(::getpid());
}

// A server on its own partition, serving from a thread, its store opened as cdkf-server opens it.
class TestServer {
 public:
  server::TrackingService& service() { return server_->service(); }
  TestServer(const testing::TempDir& tmp, const std::string& partition) {
    support::InProcessServerOptions o;
    o.db_path = tmp.File("cdkf.sqlite");
    o.version = "test";
    o.serve_dds = true;
    o.dds.dds.partition = partition;
    o.dds.workers = 2;
    auto s = support::InProcessServer::Start(o);
    EXPECT_TRUE(s.ok()) << s.status().ToString();
    if (s.ok()) server_ = std::move(*s);
  }

 private:
  std::unique_ptr<support::InProcessServer> server_;
};

ServiceArgs Args(const std::string& partition) {
  ServiceArgs a;
  a.partition = partition;
  a.timeout_ms = 5000;
  a.json = true;
  return a;
}

TEST(ServiceE2eTest, SubmittedRunEqualsOfflineTrackingAndQueriesAnswer) {
  testing::TempDir tmp;
  const std::string partition = Partition("submit");
  TestServer server(tmp, partition);
  const std::string sample = CDKF_SAMPLE_DIR;
  ServiceArgs a = Args(partition);
  a.det = {"ego=" + sample + "/detection/ego", "1=" + sample + "/detection/1"};
  a.labels = sample + "/label";
  a.seqmap = sample + "/seqmap.txt";
  a.preset = "cdkf";
  a.name = "e2e-sample";
  a.batch_frames = 8;
  a.window = 3;
  std::ostringstream out, err;
  ASSERT_EQ(RunSubmit(a, out, err), 0) << err.str();
  const nlohmann::json result = nlohmann::json::parse(out.str());
  EXPECT_EQ(result["run"]["frames"], 120);

  // Offline: the same preset through the pipeline (cdkf track), evaluated from its result files
  // (cdkf eval) in the 3d protocol.
  auto seqmap = *dataset::ReadSeqmap(a.seqmap);
  const tracker::CdkfParams params = *dataset::PresetByName("cdkf");
  int next_id = 1;
  std::vector<eval::SequenceData> offline;
  for (const auto& e : seqmap) {
    auto frames =
        *dataset::ReadAgentFrames({sample + "/detection/ego", sample + "/detection/1"}, e);
    const auto outputs = tracker::TrackSequence(params, frames, &next_id);
    eval::SequenceData sd{e.name,
                          e.num_frames(),
                          *dataset::ReadTrackingFile(sample + "/label/" + e.name + ".txt",
                                                     dataset::TrackingFileKind::kLabels),
                          {}};
    std::string text;  // what cdkf track writes; cdkf eval reads it back
    for (size_t f = 0; f < outputs.size(); ++f)
      for (const auto& t : outputs[f]) text += dataset::FormatResultLine(static_cast<int>(f), t);
    ASSERT_TRUE(dataset::WriteTextFile(tmp.File("offline.txt"), text).ok());
    sd.results =
        *dataset::ReadTrackingFile(tmp.File("offline.txt"), dataset::TrackingFileKind::kResults);
    offline.push_back(sd);
  }
  eval::EvalOptions opt;
  opt.protocol = eval::Protocol::k3d;
  nlohmann::json want = dataset::SummaryToJson(*eval::EvaluateTracking(offline, opt), false);
  eval::TrackEvalOptions trackeval;  // HOTA and identity beside AB3DMOT's metrics
  trackeval.clear = false;
  want.update(dataset::TrackEvalToJson(eval::EvaluateTrackEval(offline, trackeval)->overall, true,
                                       true, false));
  EXPECT_EQ(result["evaluation"]["overall"]["3d"], want);

  std::ostringstream runs_out, runs_err;
  ASSERT_EQ(RunRuns(Args(partition), runs_out, runs_err), 0) << runs_err.str();
  const nlohmann::json runs = nlohmann::json::parse(runs_out.str())["runs"];
  ASSERT_EQ(runs.size(), 1u);
  for (const char* k : {"id", "name", "preset", "status", "created"})
    EXPECT_TRUE(runs[0].contains(k)) << k;
  EXPECT_EQ(runs[0]["status"], "complete");
  EXPECT_EQ(runs[0]["name"], "e2e-sample");

  ServiceArgs s = Args(partition);
  s.run_id = runs[0]["id"].get<int64_t>();
  std::ostringstream sum_out, sum_err;
  ASSERT_EQ(RunSummary(s, sum_out, sum_err), 0) << sum_err.str();
  EXPECT_EQ(nlohmann::json::parse(sum_out.str())["evaluation"], result["evaluation"]);

  std::ostringstream st_out, st_err;
  ASSERT_EQ(RunStatus(Args(partition), st_out, st_err), 0) << st_err.str();
  const nlohmann::json status = nlohmann::json::parse(st_out.str());
  EXPECT_EQ(status["version"], "test");
  // The time per stage: 15 batches of 8 frames and one EndRun went through the server.
  for (const char* stage : {"queue", "track", "commit_queue", "commit", "batch"})
    EXPECT_EQ(status["stages"][stage]["count"], 15) << stage;
  for (const char* stage : {"evaluate", "end_run"})
    EXPECT_EQ(status["stages"][stage]["count"], 1) << stage;
  const nlohmann::json& batch = status["stages"]["batch"];
  EXPECT_GT(batch["p50_ms"].get<double>(), 0.0);
  EXPECT_LE(batch["p50_ms"].get<double>(), batch["p99_ms"].get<double>());
  EXPECT_LE(batch["p99_ms"].get<double>(), batch["max_ms"].get<double>());
  // A batch's server time holds its tracking and its commit.
  EXPECT_GE(batch["mean_ms"].get<double>(),
            status["stages"]["track"]["mean_ms"].get<double>() +
                status["stages"]["commit"]["mean_ms"].get<double>());
  ServiceArgs table = Args(partition);
  table.json = false;
  std::ostringstream tb_out, tb_err;
  ASSERT_EQ(RunStatus(table, tb_out, tb_err), 0) << tb_err.str();
  EXPECT_NE(tb_out.str().find("is up"), std::string::npos) << tb_out.str();
  EXPECT_NE(tb_out.str().find("p99 [ms]"), std::string::npos) << tb_out.str();
  EXPECT_NE(tb_out.str().find("  commit_queue "), std::string::npos) << tb_out.str();

  // A missing run is a server-side error: exit 4 with the server's message.
  s.run_id = 424242;
  std::ostringstream bad_out, bad_err;
  EXPECT_EQ(RunSummary(s, bad_out, bad_err), 4);
  EXPECT_NE(bad_err.str().find("424242"), std::string::npos) << bad_err.str();
}

// Late agents over the service: cdkf submit --agent-delay / --agent-latency sends each late
// agent's boxes with their age, the server validates, stores and compensates them, and the run's
// tracks are cdkf track's for the same delays, file for file.
TEST(ServiceE2eTest, ALateAgentsRunEqualsCdkfTrackWithTheSameDelays) {
  testing::TempDir tmp;
  const std::string partition = Partition("late");
  TestServer server(tmp, partition);
  const std::string sample = CDKF_SAMPLE_DIR;
  const std::vector<std::string> det = {"ego=" + sample + "/detection/ego",
                                        "1=" + sample + "/detection/1"};
  struct Link {
    std::vector<std::string> delay, latency;
  };
  int k = 0;
  for (const Link& link : {Link{{"1=2"}, {}}, Link{{}, {"1=150:80"}}}) {
    ServiceArgs a = Args(partition);
    a.det = det;
    a.seqmap = sample + "/seqmap.txt";
    a.labels = sample + "/label";
    a.preset = "cdkf";
    a.name = "late-" + std::to_string(k);
    a.agent_delay = link.delay;
    a.agent_latency = link.latency;
    a.latency_seed = 5;
    a.batch_frames = 7;
    std::ostringstream out, err;
    ASSERT_EQ(RunSubmit(a, out, err), 0) << err.str();
    ServiceArgs e = Args(partition);
    e.run_id = nlohmann::json::parse(out.str())["run"]["id"].get<int64_t>();
    e.out_dir = tmp.File("export-" + std::to_string(k));
    std::ostringstream ex, ex_err;
    ASSERT_EQ(RunExport(e, ex, ex_err), 0) << ex_err.str();

    TrackArgs t;
    t.det = det;
    t.seqmap = a.seqmap;
    t.preset = "cdkf";
    t.out = tmp.File("track-" + std::to_string(k));
    t.agent_delay = link.delay;
    t.agent_latency = link.latency;
    t.latency_seed = 5;
    std::ostringstream t_out, t_err;
    ASSERT_EQ(RunTrack(t, t_out, t_err), 0) << t_err.str();
    t.out = tmp.File("uncompensated-" + std::to_string(k));
    t.no_latency_compensation = true;
    ASSERT_EQ(RunTrack(t, t_out, t_err), 0) << t_err.str();
    bool compensation_moved_something = false;
    const std::vector<dataset::SeqmapEntry> seqmap = *dataset::ReadSeqmap(a.seqmap);
    for (const dataset::SeqmapEntry& entry : seqmap) {
      const std::string file = "/" + entry.name + ".txt";
      const std::string exported = support::ReadFile(e.out_dir + file);
      EXPECT_EQ(exported, support::ReadFile(tmp.File("track-" + std::to_string(k)) + file))
          << entry.name << " " << k;
      compensation_moved_something |=
          exported != support::ReadFile(tmp.File("uncompensated-" + std::to_string(k)) + file);
    }
    EXPECT_TRUE(compensation_moved_something) << k;
    ++k;
  }
}

TEST(ServiceE2eTest, WithoutAServerTheClientExitsWithCode3) {
  ServiceArgs a = Args(Partition("noserver"));
  a.timeout_ms = 300;
  std::ostringstream out, err;
  EXPECT_EQ(RunStatus(a, out, err), 3);
  EXPECT_NE(err.str().find("no cdkf-server answered"), std::string::npos) << err.str();
}

// A resume replays the run's stored frames (a second for a long run): it runs on the run's
// executor, so the server answers other requests meanwhile (it used to replay on the request
// thread and hold up every other request until the replay was done).
TEST(ServiceE2eTest, AResumeReplayDoesNotHoldUpOtherRequests) {
  testing::TempDir tmp;
  const std::string partition = Partition("resume-off-thread");
  TestServer server(tmp, partition);
  // A long run, stored and then failed (aborted) so that a resume must replay all of it.
  server::RunSpec spec;
  spec.name = "long";
  spec.preset = "cdkf";
  const server::BegunRun begun = *server.service().BeginRun(spec, server::Caller::Local());
  const int64_t run = begun.run;
  constexpr int kFrames = 4000, kBoxes = 40, kBatch = 500;
  for (int b = 0; b < kFrames / kBatch; ++b) {
    std::vector<server::FrameInput> frames;
    for (int f = b * kBatch; f < (b + 1) * kBatch; ++f) {
      server::FrameInput in;
      in.sequence = "0000";
      in.frame = f;
      in.timestamp = 0.1 * f;
      in.agents.resize(1);
      for (int k = 0; k < kBoxes; ++k) {
        tracker::Detection d;
        d.box = Box3D{-60.0 + 3.0 * k + 0.05 * f, -1, 5.0 + (k % 5) * 6.0, 4, 1.8, 1.5, 0};
        d.score = 0.9;
        in.agents[0].detections.push_back(d);
      }
      frames.push_back(std::move(in));
    }
    ASSERT_TRUE(server::SubmitFrames(server.service(), run, b, std::move(frames)).ok());
  }
  ASSERT_TRUE(server.service().AbortRun(run, "to resume it").ok());

  transport::DdsConfig dds;
  dds.partition = partition;
  auto resumer = Session::Create(dds, std::chrono::milliseconds(30000), 0);
  auto asker = Session::Create(dds, std::chrono::milliseconds(30000), 0);
  ASSERT_TRUE(resumer.ok() && asker.ok());
  // Both sessions matched with the server before the measurement.
  ASSERT_TRUE((*resumer)->Ask(protocol::StatusRequest{}).ok());
  ASSERT_TRUE((*asker)->Ask(protocol::StatusRequest{}).ok());

  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  Clock::time_point resumed;
  Result<protocol::ResumeReply> resume = Status::Internal("not answered");
  std::thread t([&] {
    resume = (*resumer)->Ask(protocol::ResumeRequest{run, begun.credential});
    resumed = Clock::now();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the replay is under way
  Result<protocol::StatusReply> status = (*asker)->Ask(protocol::StatusRequest{});
  const Clock::time_point answered = Clock::now();
  t.join();
  ASSERT_TRUE(status.ok()) << status.status().ToString();
  ASSERT_TRUE(resume.ok()) << resume.status().ToString();
  EXPECT_TRUE(resume->replayed);
  EXPECT_EQ(resume->frames, kFrames);
  EXPECT_EQ(resume->next_batch, kFrames / kBatch);
  const double replay_ms = std::chrono::duration<double, std::milli>(resumed - start).count();
  const double status_ms = std::chrono::duration<double, std::milli>(answered - start).count();
  // The check means something only when the replay outlasts the status request's round trip.
  ASSERT_GT(replay_ms, 100) << "the replay was too short to tell";
  // Answered during the replay, not as it ends (a reply queued behind it comes microseconds
  // after the resume's).
  EXPECT_LT(status_ms, replay_ms / 2) << "the status request waited for the replay (" << status_ms
                                      << " ms; replay " << replay_ms << " ms)";
}

}  // namespace
}  // namespace cdkf::client
