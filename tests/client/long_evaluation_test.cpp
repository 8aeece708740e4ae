// `cdkf submit` and an evaluation longer than its --timeout (a request timeout, not a limit of
// the evaluation): the real server pauses before each evaluation (CDKF_FAULT_EVAL_PAUSE_MS, fault
// injection), and the client waits while the run's summary shows it still ending, saying so; exit
// 3 ("no server answered") is kept for a server that stops answering while it waits.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/support/process.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using namespace std::chrono_literals;
using support::ChildProcess;
using support::ReadFile;
using testing::BinPath;

std::unique_ptr<ChildProcess> PausingServer(const testing::TempDir& tmp,
                                            const std::string& partition, int pause_ms) {
  return std::make_unique<ChildProcess>(
      BinPath("cdkf-server"),
      std::vector<std::string>{"--db", tmp.File("cdkf.sqlite"), "--partition", partition}, "",
      tmp.File("server.log"),
      std::vector<std::string>{"CDKF_FAULT_EVAL_PAUSE_MS=" + std::to_string(pause_ms)});
}

std::vector<std::string> Submit(const std::string& partition, int timeout_ms) {
  return testing::SampleSubmitArgv(
      partition, {"--batch", "40", "--timeout", std::to_string(timeout_ms), "--json", "--name",
                  "long-evaluation"});
}

bool WaitUntilUp(const std::string& partition) {
  std::string out;
  for (int i = 0; i < 30; ++i) {
    if (testing::RunBinary("status --timeout 2000 --partition " + partition, &out) == 0) {
      return true;
    }
  }
  return false;
}

TEST(LongEvaluationTest, SubmitWaitsForAnEvaluationLongerThanItsTimeout) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-long-eval-" + std::to_string(::getpid());
  std::unique_ptr<ChildProcess> server = PausingServer(tmp, partition, 2000);
  ASSERT_TRUE(WaitUntilUp(partition)) << ReadFile(tmp.File("server.log"));
  ChildProcess submit(BinPath("cdkf"), Submit(partition, 400), tmp.File("out"), tmp.File("err"));
  EXPECT_EQ(submit.Wait(60s), 0) << ReadFile(tmp.File("err"));
  const std::string err = ReadFile(tmp.File("err"));
  EXPECT_NE(err.find("waiting for the evaluation of run 1"), std::string::npos) << err;
  const nlohmann::json out = nlohmann::json::parse(ReadFile(tmp.File("out")), nullptr, false);
  ASSERT_TRUE(out.is_object()) << ReadFile(tmp.File("out"));
  EXPECT_EQ(out["run"]["frames"], 120);
  EXPECT_TRUE(out["evaluation"]["overall"].is_object());
  EXPECT_NE(ReadFile(tmp.File("server.log")).find("pausing 2000 ms before the evaluation of run 1"),
            std::string::npos);
  EXPECT_EQ(server->Signal(SIGTERM), 0);
}

TEST(LongEvaluationTest, AServerThatDiesDuringTheEvaluationIsNoServerAnswered) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-long-eval-dies-" + std::to_string(::getpid());
  std::unique_ptr<ChildProcess> server = PausingServer(tmp, partition, 30000);
  ASSERT_TRUE(WaitUntilUp(partition)) << ReadFile(tmp.File("server.log"));
  std::vector<std::string> args = Submit(partition, 500);
  args.insert(args.end(), {"--failover", "2"});  // no other server will take the run over
  ChildProcess submit(BinPath("cdkf"), args, tmp.File("out"), tmp.File("err"));
  for (int i = 0; i < 300; ++i) {
    if (ReadFile(tmp.File("server.log")).find("before the evaluation") != std::string::npos) break;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_NE(ReadFile(tmp.File("server.log")).find("before the evaluation"), std::string::npos);
  server->Signal(SIGKILL);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(submit.Wait(120s), 3) << ReadFile(tmp.File("err"));
  const std::string err = ReadFile(tmp.File("err"));
  EXPECT_NE(err.find("stopped answering"), std::string::npos) << err;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 30s);
}

}  // namespace
}  // namespace cdkf::client
