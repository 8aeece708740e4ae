// A single SQLite cdkf-server (no --shared) killed with SIGKILL under a running `cdkf submit`
// (issue 29, item 7): the client fails as soon as the server has left DDS discovery, saying so
// and how to continue, instead of running its failover loop three times (207 s) when nothing can
// take the run over; restarted, the server continues the run with `cdkf submit --resume`.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <memory>
#include <string>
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

std::vector<std::string> SubmitArgs(const std::string& partition,
                                    const std::vector<std::string>& extra) {
  std::vector<std::string> options = {"--batch", "4", "--window", "1", "--timeout", "5000"};
  options.insert(options.end(), extra.begin(), extra.end());
  return testing::SampleSubmitArgv(partition, options);
}

bool WaitUntilUp(const std::string& partition) {
  std::string out;
  for (int i = 0; i < 30; ++i) {
    if (testing::RunBinary("status --partition " + partition + " --timeout 2000", &out) == 0) {
      return true;
    }
  }
  return false;
}

TEST(LoneServerGoneTest, SubmitFailsFastWhenItsUnsharedServerDiesAndResumeContinues) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-gone-" + std::to_string(::getpid());
  const std::string db = tmp.File("cdkf.sqlite");
  // Pauses inside every commit, so that the kill lands mid-run.
  auto server = std::make_unique<ChildProcess>(
      testing::BinPath("cdkf-server"),
      std::vector<std::string>{"--db", db, "--partition", partition}, "", tmp.File("server.log"),
      std::vector<std::string>{"CDKF_FAULT_COMMIT_PAUSE_MS=200"});
  ASSERT_TRUE(WaitUntilUp(partition)) << ReadFile(tmp.File("server.log"));

  const std::string err = tmp.File("submit.err");
  ChildProcess submit(testing::BinPath("cdkf"), SubmitArgs(partition, {"--name", "gone"}), "", err);
  ASSERT_TRUE(server->WaitForLog("inside the commit of batch 3 of run 1", 60s))
      << ReadFile(tmp.File("server.log"));
  EXPECT_EQ(server->Signal(SIGKILL), 128 + SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  const int code = submit.Wait(300s);
  const auto took = std::chrono::steady_clock::now() - killed;
  const std::string text = ReadFile(err);
  EXPECT_EQ(code, 3) << text;
  // Before: three failover loops of 60 s, 207 s in all. After: the DDS lease (10 s) and a poll.
  EXPECT_LT(took, 60s) << text;
  EXPECT_NE(text.find("is gone: it left DDS discovery"), std::string::npos) << text;
  EXPECT_EQ(text.find("trying to continue it on another server"), std::string::npos) << text;
  EXPECT_NE(text.find("continue it with `cdkf submit --resume 1`"), std::string::npos) << text;

  // Restarted on its database, the server continues the run.
  server = std::make_unique<ChildProcess>(
      testing::BinPath("cdkf-server"),
      std::vector<std::string>{"--db", db, "--partition", partition}, "", tmp.File("server2.log"));
  ASSERT_TRUE(WaitUntilUp(partition)) << ReadFile(tmp.File("server2.log"));
  std::string out;
  std::string args;
  for (const std::string& a : SubmitArgs(partition, {"--resume", "1"})) args += " " + a;
  EXPECT_EQ(testing::RunBinary(args, &out), 0) << out;
  EXPECT_NE(out.find("run 1 complete, 120 frames"), std::string::npos) << out;
  EXPECT_EQ(server->Signal(SIGTERM), 0);
}

}  // namespace
}  // namespace cdkf::client
