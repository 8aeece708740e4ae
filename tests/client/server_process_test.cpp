// The real cdkf-server process (build/bin/cdkf-server) over Cyclone DDS on loopback with a SQLite
// file in a temp dir, driven by the client commands: submit, query, compare, export, two clients
// at once, resent batches, a client that starts before the server, and a restart between runs.
#include "server_process.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "commands.h"
#include "rpc.h"
#include "sample_submission.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using testing::ServerProcess;

std::string Partition(const char* test) {
  return std::string("cdkf-proc-") + test + "-" + std::to_string(::getpid());
}

ServiceArgs Submission(const std::string& partition, const std::string& name,
                       const std::string& preset) {
  return testing::SampleSubmission(partition, name, preset, 10);
}

nlohmann::json Runs(const std::string& partition) {
  ServiceArgs a;
  a.partition = partition;
  a.json = true;
  std::ostringstream out, err;
  EXPECT_EQ(RunRuns(a, out, err), 0) << err.str();
  return nlohmann::json::parse(out.str())["runs"];
}

TEST(ServerProcessTest, SubmitQueryCompareExportAndRestartKeepsHistory) {
  testing::TempDir tmp;
  const std::string partition = Partition("main");
  const std::string db = tmp.File("cdkf.sqlite");
  auto server = std::make_unique<ServerProcess>(db, partition);
  // Two clients at once.
  int rc_a = -1, rc_b = -1;
  std::ostringstream out_a, err_a, out_b, err_b;
  std::thread ta(
      [&] { rc_a = RunSubmit(Submission(partition, "proc-cdkf", "cdkf"), out_a, err_a); });
  std::thread tb(
      [&] { rc_b = RunSubmit(Submission(partition, "proc-ab3dmot", "ab3dmot"), out_b, err_b); });
  ta.join();
  tb.join();
  ASSERT_EQ(rc_a, 0) << err_a.str();
  ASSERT_EQ(rc_b, 0) << err_b.str();
  const int64_t run_a = nlohmann::json::parse(out_a.str())["run"]["id"].get<int64_t>();
  const int64_t run_b = nlohmann::json::parse(out_b.str())["run"]["id"].get<int64_t>();
  EXPECT_NE(run_a, run_b);

  ServiceArgs c;
  c.partition = partition;
  c.json = true;
  c.run_ids = {run_b, run_a};
  std::ostringstream cmp, cmp_err;
  ASSERT_EQ(RunCompare(c, cmp, cmp_err), 0) << cmp_err.str();
  const nlohmann::json j = nlohmann::json::parse(cmp.str());
  EXPECT_EQ(j["baseline"], run_b);
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][1]["run"]["id"], run_a);
  EXPECT_TRUE(j["runs"][1]["delta"]["3d"]["samota"].is_number());
  EXPECT_TRUE(j["runs"][1]["delta"]["3d"]["ids"].is_number_integer());

  ServiceArgs e;
  e.partition = partition;
  e.run_id = run_a;
  e.out_dir = tmp.File("export");
  std::ostringstream ex, ex_err;
  ASSERT_EQ(RunExport(e, ex, ex_err), 0) << ex_err.str();
  // The exported files evaluate to the server's stored evaluation.
  EvalArgs ev;
  ev.labels = std::string(CDKF_SAMPLE_DIR) + "/label";
  ev.seqmap = std::string(CDKF_SAMPLE_DIR) + "/seqmap.txt";
  ev.results = e.out_dir;
  ev.protocol = "3d";
  ev.json = true;
  std::ostringstream eo, ee;
  ASSERT_EQ(RunEval(ev, eo, ee), 0) << ee.str();
  const nlohmann::json offline = nlohmann::json::parse(eo.str())["metrics"];
  const nlohmann::json stored = nlohmann::json::parse(out_a.str())["evaluation"]["overall"]["3d"];
  for (const char* k : {"samota", "amota", "amotp", "mota", "tp", "fp", "fn", "ids"}) {
    EXPECT_EQ(offline[k], stored[k]) << k;
  }

  // Restart: the history is intact.
  EXPECT_EQ(server->Stop(), 0);
  server = std::make_unique<ServerProcess>(db, partition);
  const nlohmann::json runs = Runs(partition);
  ASSERT_EQ(runs.size(), 2u);
  for (const auto& r : runs) EXPECT_EQ(r["status"], "complete");
  EXPECT_EQ(server->Stop(), 0);
}

TEST(ServerProcessTest, ResentBatchesAndAClientThatStartsFirst) {
  testing::TempDir tmp;
  const std::string partition = Partition("resend");
  // The client starts first and waits (up to its timeout) for the server.
  ServiceArgs a = Submission(partition, "early", "cdkf");
  int rc = -1;
  std::ostringstream out, err;
  std::thread client([&] { rc = RunSubmit(a, out, err); });
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  client.join();
  ASSERT_EQ(rc, 0) << err.str();
  EXPECT_EQ(nlohmann::json::parse(out.str())["run"]["frames"], 120);

  // A resent batch: batch 1 goes out twice; the server acknowledges both and commits it once.
  auto session = Session::Create(
      [&] {
        transport::DdsConfig c;
        c.partition = partition;
        return c;
      }(),
      std::chrono::milliseconds(5000), 2);
  ASSERT_TRUE(session.ok()) << session.status().ToString();
  transport::Request begin;
  begin.kind = static_cast<int32_t>(transport::RequestKind::kBeginRun);
  begin.body = R"({"name": "resend", "preset": "ab3dmot"})";
  Result<transport::Reply> begun = (*session)->Call(begin);
  ASSERT_TRUE(begun.ok()) << begun.status().message();
  const int64_t run = begun->run_id;
  auto batch = [&](int64_t n) {
    transport::FrameBatch b;
    b.run_id = run;
    b.batch = n;
    for (int f = 0; f < 5; ++f) {
      transport::Frame fr;
      fr.sequence = "0000";
      fr.frame = static_cast<int32_t>(n * 5 + f);
      transport::AgentFrame ag;
      ag.agent = "ego";
      ag.ego_T_agent = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
      ag.detections.push_back({Box3D{10.0 + fr.frame, -1, 2, 4.5, 1.9, 1.6, 0}, 0.9, 2});
      fr.agents.push_back(ag);
      b.frames.push_back(fr);
    }
    return b;
  };
  std::vector<bool> duplicate;
  const Status streamed = (*session)->Stream(
      {batch(0), batch(1), batch(1), batch(2)}, 1,
      [&](const protocol::BatchAck& a, size_t) { duplicate.push_back(a.duplicate); });
  ASSERT_TRUE(streamed.ok()) << streamed.message();
  EXPECT_EQ(duplicate, (std::vector<bool>{false, false, true, false}));
  transport::Request end;
  end.kind = static_cast<int32_t>(transport::RequestKind::kEndRun);
  end.run_id = run;
  Result<transport::Reply> ended = (*session)->Call(end);
  ASSERT_TRUE(ended.ok()) << ended.status().message();
  EXPECT_EQ(ended->last_frame_committed, 15) << "the resent batch was committed once";
}

TEST(ServerProcessTest, BadServerConfigIsAnErrorNamingTheKey) {
  testing::TempDir tmp;
  { std::ofstream(tmp.File("server.json")) << R"({"workers": 2, "databse": "x.sqlite"})"; }
  const std::string cmd = std::string(CDKF_BIN_DIR) + "/cdkf-server --config " +
                          tmp.File("server.json") + " --db " + tmp.File("db.sqlite") + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string output;
  char buf[512];
  while (std::fgets(buf, sizeof(buf), p)) output += buf;
  const int status = ::pclose(p);
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(output.find("unknown key 'databse'"), std::string::npos) << output;
}

}  // namespace
}  // namespace cdkf::client
