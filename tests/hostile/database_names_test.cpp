// One database, several names (issue 29, item 6), and a crafted --db file (item 9), through the
// real programs: a second cdkf-server on a symlink to the first one's database, or on a hard
// link of it, refuses to start, and the first server's run in progress is not marked
// interrupted under it; `cdkf runs --db` of a file with a view of its own refuses it at once.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cdkf/protocol/wire_frames.h"
#include "cdkf/support/process.h"
#include "client/sample_submission.h"
#include "rpc.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

std::string Partition(const std::string& what) {
  return "cdkf-db-names-" + what + "-" + std::to_string(::getpid());
}

// Starts cdkf-server on `db` and waits for its exit: it must refuse. Returns what it logged.
std::string RefusedServerLog(const testing::TempDir& tmp, const std::string& db,
                             const std::string& partition) {
  const std::string log = tmp.File("refused-" + std::to_string(::rand()) + ".log");
  support::ChildProcess second(testing::BinPath("cdkf-server"),
                               {"--db", db, "--partition", partition, "--discovery-ms", "0"}, "",
                               log);
  EXPECT_NE(second.Wait(std::chrono::seconds(60)), 0) << "a second server started on " << db;
  return support::ReadFile(log);
}

TEST(DatabaseNamesTest, ASecondServerOnASymlinkOrAHardLinkIsRefusedAndTheFirstRunGoesOn) {
  testing::TempDir tmp;
  const std::string db = tmp.File("cdkf.sqlite");
  const std::string partition = Partition("links");
  support::ChildProcess first(testing::BinPath("cdkf-server"),
                              {"--db", db, "--partition", partition}, "", tmp.File("first.log"));
  ASSERT_TRUE(first.WaitForLog("serving", std::chrono::seconds(60)))
      << support::ReadFile(tmp.File("first.log"));
  // A run in progress: begun, its first batch committed, not ended.
  std::unique_ptr<Session> client = testing::TestSession(partition);
  ASSERT_TRUE(client);
  testing::SampleRun run = testing::BeginSampleRun(*client, "in progress");
  ASSERT_NE(run.run_id, 0);
  std::vector<transport::FrameBatch>& batches = run.batches;
  ASSERT_TRUE(client->Stream({batches.front()}, 1, [](const protocol::BatchAck&, size_t) {}).ok());
  std::string out;
  const std::string sample = CDKF_SAMPLE_DIR;
  std::filesystem::create_symlink(db, tmp.File("link.sqlite"));
  const std::string by_symlink = RefusedServerLog(tmp, tmp.File("link.sqlite"), partition + "b");
  EXPECT_NE(by_symlink.find("is in use by another cdkf-server"), std::string::npos) << by_symlink;

  ASSERT_EQ(::link(db.c_str(), tmp.File("hard.sqlite").c_str()), 0);
  const std::string by_hard_link = RefusedServerLog(tmp, tmp.File("hard.sqlite"), partition + "c");
  EXPECT_NE(by_hard_link.find("has 2 hard links"), std::string::npos) << by_hard_link;
  std::filesystem::remove(tmp.File("hard.sqlite"));

  // The run in progress was not marked interrupted: it goes on and completes.
  batches.erase(batches.begin());
  ASSERT_TRUE(client->Stream(batches, 4, [](const protocol::BatchAck&, size_t) {}).ok());
  protocol::EndRunRequest end;
  end.run_id = run.run_id;
  Result<protocol::EndRunReply> ended = client->Ask(end);
  ASSERT_TRUE(ended.ok()) << ended.status().ToString();

  // The first server serves on, and a submission through it completes.
  ASSERT_EQ(testing::RunBinary("submit --partition " + partition + " --det ego=" + sample +
                                   "/detection/ego --labels " + sample + "/label --seqmap " +
                                   sample + "/seqmap.txt --preset ab3dmot --name after --json",
                               &out),
            0)
      << out;
  ASSERT_EQ(testing::RunBinary("runs --json --partition " + partition, &out), 0) << out;
  const nlohmann::json runs = nlohmann::json::parse(out, nullptr, false);
  ASSERT_TRUE(runs.contains("runs")) << out;
  ASSERT_EQ(runs["runs"].size(), 2u) << out;
  for (const nlohmann::json& r : runs["runs"]) EXPECT_EQ(r["status"], "complete") << out;
}

TEST(DatabaseNamesTest, RunsDbRefusesACraftedFileAtOnce) {
  testing::TempDir tmp;
  const std::string db = tmp.File("crafted.sqlite");
  {
    // A real database first (a server made it), then a view of its own.
    support::ChildProcess server(testing::BinPath("cdkf-server"),
                                 {"--db", db, "--partition", Partition("crafted")}, "",
                                 tmp.File("server.log"));
    ASSERT_TRUE(server.WaitForLog("serving", std::chrono::seconds(60)));
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw,
                         "CREATE VIEW forever AS WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL "
                         "SELECT x + 1 FROM c) SELECT x FROM c",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(raw);
  std::string out;
  for (const char* command : {"runs", "show 1", "summary 1"}) {
    EXPECT_NE(testing::RunBinary(std::string(command) + " --db " + db, &out), 0) << out;
    EXPECT_NE(out.find("not a CDKF-Track database"), std::string::npos) << command << ": " << out;
    EXPECT_NE(out.find("view 'forever' is not part of the schema"), std::string::npos) << out;
  }
}

}  // namespace
}  // namespace cdkf::client
