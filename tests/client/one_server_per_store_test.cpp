// One database, one server; one partition, one database (issue 19). A second cdkf-server on the
// same SQLite file refuses to start and names the holder; a second server with another database
// on the same partition refuses to start and names the first; a client that still sees two
// databases answer (servers forced beside each other) refuses to print either's answer. In each
// case nothing of the first server's runs changes.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include "cdkf/support/process.h"
#include "rpc.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

std::string Partition(const std::string& what) {
  return "cdkf-one-" + what + "-" + std::to_string(::getpid());
}

// Waits until a server answers `cdkf status` in the partition.
void WaitForServer(const std::string& partition) {
  std::string out;
  ASSERT_EQ(testing::RunBinary("status --partition " + partition + " --timeout 10000", &out), 0)
      << out;
}

// `cdkf-server ARGS` to its exit; its exit code, with stdout and stderr in *out.
int ServerExit(const std::string& args, std::string* out) {
  return support::Shell(testing::BinPath("cdkf-server") + " " + args + " 2>&1", out);
}

TEST(OneServerPerStoreTest, ASecondServerOnTheSameDatabaseRefusesAndTheFirstsRunGoesOn) {
  testing::TempDir tmp;
  const std::string db = tmp.File("cdkf.sqlite");
  const std::string partition = Partition("file");
  testing::ServerProcess first(db, partition);
  ASSERT_NO_FATAL_FAILURE(WaitForServer(partition));
  std::unique_ptr<Session> client = testing::TestSession(partition);
  ASSERT_TRUE(client);
  testing::SampleRun run = testing::BeginSampleRun(*client, "first's");
  ASSERT_NE(run.run_id, 0);
  std::vector<transport::FrameBatch>& batches = run.batches;
  const size_t half = batches.size() / 2;
  ASSERT_TRUE(client
                  ->Stream({batches.begin(), batches.begin() + half}, 4,
                           [](const protocol::BatchAck&, size_t) {})
                  .ok());

  // Another partition, so that only the database is shared.
  std::string out;
  EXPECT_EQ(ServerExit("--db " + db + " --partition " + Partition("file-other"), &out), 1) << out;
  EXPECT_NE(out.find(db + " is in use by another cdkf-server (host "), std::string::npos) << out;
  EXPECT_NE(out.find("pid " + std::to_string(first.pid())), std::string::npos) << out;

  // The first server's run was not marked interrupted: it takes the rest and completes.
  ASSERT_TRUE(client
                  ->Stream({batches.begin() + half, batches.end()}, 4,
                           [](const protocol::BatchAck&, size_t) {})
                  .ok());
  Result<protocol::EndRunReply> end = client->Ask(protocol::EndRunRequest{run.run_id, ""});
  ASSERT_TRUE(end.ok()) << end.status().ToString();
  EXPECT_EQ(end->frames, static_cast<int64_t>(testing::SampleWireFrames().size()));
  EXPECT_EQ(first.Stop(), 0);
}

TEST(OneServerPerStoreTest, ASecondServerWithAnotherDatabaseOnThePartitionRefuses) {
  testing::TempDir tmp;
  const std::string partition = Partition("two");
  testing::ServerProcess first(tmp.File("first.sqlite"), partition);
  ASSERT_NO_FATAL_FAILURE(WaitForServer(partition));
  const std::string second_db = tmp.File("second.sqlite");
  std::string out;
  EXPECT_EQ(ServerExit("--db " + second_db + " --partition " + partition, &out), 1) << out;
  EXPECT_NE(out.find("another cdkf-server serves partition '" + partition + "'"), std::string::npos)
      << out;
  EXPECT_NE(out.find("pid " + std::to_string(first.pid())), std::string::npos) << out;
  EXPECT_NE(out.find("first.sqlite"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(second_db)) << "the refused server created its database";
  // Beside it, in a partition of its own, it starts.
  testing::ServerProcess beside(second_db, Partition("two-beside"));
  ASSERT_NO_FATAL_FAILURE(WaitForServer(Partition("two-beside")));
  EXPECT_EQ(beside.Stop(), 0);
  EXPECT_EQ(first.Stop(), 0);
}

TEST(OneServerPerStoreTest, AClientRefusesToMixTheAnswersOfTwoDatabases) {
  testing::TempDir tmp;
  const std::string partition = Partition("mixed");
  // Forced beside each other: neither looks for the other.
  testing::ServerProcess a(tmp.File("a.sqlite"), partition, {"--discovery-ms", "0"},
                           tmp.File("a.log"));
  testing::ServerProcess b(tmp.File("b.sqlite"), partition, {"--discovery-ms", "0"},
                           tmp.File("b.log"));
  std::string out;
  int code = 0;
  for (int i = 0; i < 50; ++i) {  // until both servers' participants are discovered
    code = testing::RunBinary("runs --json --partition " + partition + " --timeout 10000", &out);
    if (code != 0) break;
  }
  EXPECT_EQ(code, 3) << out;
  EXPECT_NE(
      out.find("cdkf-servers with different databases answer in partition '" + partition + "'"),
      std::string::npos)
      << out;
  EXPECT_NE(out.find("a.sqlite"), std::string::npos) << out;
  EXPECT_NE(out.find("b.sqlite"), std::string::npos) << out;
  // Each server says so in its log once it sees the other (its check runs every second).
  for (const char* log : {"a.log", "b.log"}) {
    std::string text;
    for (int i = 0; i < 50 && text.find("WARN") == std::string::npos; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      std::ifstream in(tmp.File(log));
      text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    EXPECT_NE(text.find("WARN cdkf-server: another cdkf-server serves partition '" + partition),
              std::string::npos)
        << log << ":\n"
        << text;
  }
  EXPECT_EQ(a.Stop(), 0);
  EXPECT_EQ(b.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
