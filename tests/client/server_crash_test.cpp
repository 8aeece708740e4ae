// Nothing acknowledged is lost: the real cdkf-server is killed with SIGKILL during commits and
// between batches, its database runs out of room, and its files turn read-only; each time the
// database passes PRAGMA integrity_check, holds exactly the batches committed before the fault,
// names the run interrupted or failed (never complete), and `cdkf submit --resume RUN` finishes
// the run with the same tracks (exported files byte for byte) and evaluation as a run that was
// never interrupted.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "cdkf/support/process.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"
#include "tmpfs.h"

namespace cdkf::client {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using support::ChildProcess;
using support::ReadFile;
using testing::BinPath;
using testing::TempDir;
using testing::Tmpfs;

std::string Partition(const char* test) {
  return std::string("cdkf-crash-") + test + "-" + std::to_string(::getpid());
}

// A server on `db`; with `pause_ms` > 0 it pauses that long inside every batch's commit.
std::unique_ptr<ChildProcess> StartServer(const std::string& db, const std::string& partition,
                                          const std::string& log, int pause_ms = 0) {
  std::vector<std::string> env;
  if (pause_ms > 0) env.push_back("CDKF_FAULT_COMMIT_PAUSE_MS=" + std::to_string(pause_ms));
  return std::make_unique<ChildProcess>(
      BinPath("cdkf-server"), std::vector<std::string>{"--db", db, "--partition", partition}, "",
      log, env);
}

// Waits until the server answers `cdkf status` (a loaded machine can take seconds to start one).
bool WaitUntilUp(const TempDir& tmp, const std::string& partition);

// `cdkf submit` of data/sample in batches of 10 frames, one batch in flight.
std::vector<std::string> SubmitArgs(const std::string& partition,
                                    const std::vector<std::string>& extra) {
  std::vector<std::string> options = {"--batch",   "10",    "--window", "1",
                                      "--timeout", "10000", "--json"};
  options.insert(options.end(), extra.begin(), extra.end());
  return testing::SampleSubmitArgv(partition, options);
}

// Runs `cdkf ARGS` to completion; returns its exit code, stdout in *out, stderr in *err.
int Cdkf(const TempDir& tmp, const std::vector<std::string>& args, std::string* out = nullptr,
         std::string* err = nullptr) {
  static int n = 0;
  const std::string o = tmp.File("cdkf-" + std::to_string(++n) + ".out"), e = o + ".err";
  ChildProcess p(BinPath("cdkf"), args, o, e);
  const int rc = p.Wait(120s);
  if (out) *out = ReadFile(o);
  if (err) *err = ReadFile(e);
  return rc;
}

bool WaitUntilUp(const TempDir& tmp, const std::string& partition) {
  const auto end = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < end) {
    if (Cdkf(tmp, {"status", "--partition", partition, "--timeout", "2000"}) == 0) return true;
  }
  return false;
}

struct DbState {
  std::string integrity;
  std::string status;
  int64_t frames = -1;      // runs.frames
  int64_t frame_rows = -1;  // rows in frames
  std::vector<int64_t> batches;
};

// Reads the database the way an operator would, with the sqlite3 library.
DbState Inspect(const std::string& db, int64_t run) {
  DbState s;
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    ADD_FAILURE() << "cannot open " << db;
    sqlite3_close(h);
    return s;
  }
  auto each = [&](const std::string& sql, auto&& fn) {
    sqlite3_stmt* st = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
    while (sqlite3_step(st) == SQLITE_ROW) fn(st);
    sqlite3_finalize(st);
  };
  const std::string id = std::to_string(run);
  each("PRAGMA integrity_check", [&](sqlite3_stmt* st) {
    s.integrity += std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
  });
  each("SELECT status, frames FROM runs WHERE id = " + id, [&](sqlite3_stmt* st) {
    s.status = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    s.frames = sqlite3_column_int64(st, 1);
  });
  each("SELECT count(*) FROM frames WHERE run_id = " + id,
       [&](sqlite3_stmt* st) { s.frame_rows = sqlite3_column_int64(st, 0); });
  each("SELECT batch FROM batches WHERE run_id = " + id + " ORDER BY batch",
       [&](sqlite3_stmt* st) { s.batches.push_back(sqlite3_column_int64(st, 0)); });
  sqlite3_close(h);
  return s;
}

std::vector<int64_t> Iota(int64_t n) {
  std::vector<int64_t> v;
  for (int64_t i = 0; i < n; ++i) v.push_back(i);
  return v;
}

// The exported result files of a run, name -> contents.
std::map<std::string, std::string> Export(const TempDir& tmp, const std::string& partition,
                                          int64_t run, const std::string& name) {
  const std::string dir = tmp.File(name);
  std::string err;
  EXPECT_EQ(Cdkf(tmp, {"export", std::to_string(run), "--out", dir, "--partition", partition},
                 nullptr, &err),
            0)
      << err;
  std::map<std::string, std::string> files;
  for (const auto& f : std::filesystem::directory_iterator(dir))
    files[f.path().filename().string()] = ReadFile(f.path().string());
  return files;
}

json Evaluation(const TempDir& tmp, const std::string& partition, int64_t run) {
  std::string out, err;
  EXPECT_EQ(
      Cdkf(tmp, {"summary", std::to_string(run), "--json", "--partition", partition}, &out, &err),
      0)
      << err;
  return json::parse(out)["evaluation"];
}

// An uninterrupted run of the sample: its exported files and evaluation.
struct Reference {
  std::map<std::string, std::string> files;
  json evaluation;
};

const Reference& Uninterrupted() {
  static const Reference ref = [] {
    TempDir tmp;
    const std::string partition = Partition("reference");
    auto server = StartServer(tmp.File("ref.sqlite"), partition, tmp.File("server.log"));
    EXPECT_TRUE(WaitUntilUp(tmp, partition));
    std::string out, err;
    EXPECT_EQ(Cdkf(tmp, SubmitArgs(partition, {"--name", "reference"}), &out, &err), 0) << err;
    Reference r;
    r.files = Export(tmp, partition, 1, "export");
    r.evaluation = Evaluation(tmp, partition, 1);
    EXPECT_EQ(server->Signal(SIGTERM), 0);
    return r;
  }();
  return ref;
}

void ExpectEqualsReference(const TempDir& tmp, const std::string& partition, int64_t run) {
  const Reference& ref = Uninterrupted();
  ASSERT_EQ(ref.files.size(), 3u);
  EXPECT_EQ(Export(tmp, partition, run, "export-" + std::to_string(run)), ref.files)
      << "the resumed run's tracks differ from an uninterrupted run's";
  EXPECT_EQ(Evaluation(tmp, partition, run), ref.evaluation);
}

TEST(ServerCrashTest, SigkillDuringCommitsAndBetweenBatchesLosesNothingAndResumes) {
  Uninterrupted();
  TempDir tmp;
  const std::string partition = Partition("kill");
  const std::string db = tmp.File("cdkf.sqlite");
  int generation = 0;
  auto log = [&] { return tmp.File("server-" + std::to_string(generation) + ".log"); };

  // 1. Killed inside the commit of the run's first batch: the run exists with no frames.
  auto server = StartServer(db, partition, log(), 300);
  ASSERT_TRUE(WaitUntilUp(tmp, partition)) << ReadFile(log());
  {
    ChildProcess client(BinPath("cdkf"), SubmitArgs(partition, {"--name", "crash"}), "", "");
    ASSERT_TRUE(server->WaitForLog("inside the commit of batch 0 of run 1", 30s))
        << ReadFile(log());
    EXPECT_EQ(server->Signal(SIGKILL), 128 + SIGKILL);
  }
  DbState s = Inspect(db, 1);
  EXPECT_EQ(s.integrity, "ok");
  EXPECT_EQ(s.frames, 0);
  EXPECT_TRUE(s.batches.empty());

  // 2. Restarted, resumed, killed inside the commit of batch 4: batches 0-3 are all there.
  ++generation;
  server = StartServer(db, partition, log(), 300);
  ASSERT_TRUE(WaitUntilUp(tmp, partition)) << ReadFile(log());
  {
    ChildProcess client(BinPath("cdkf"), SubmitArgs(partition, {"--resume", "1"}), "", "");
    ASSERT_TRUE(server->WaitForLog("inside the commit of batch 4 of run 1", 30s))
        << ReadFile(log());
    EXPECT_NE(ReadFile(log()).find("1 runs were interrupted (1)"), std::string::npos)
        << ReadFile(log());
    EXPECT_EQ(server->Signal(SIGKILL), 128 + SIGKILL);
  }
  s = Inspect(db, 1);
  EXPECT_EQ(s.integrity, "ok");
  EXPECT_EQ(s.batches, Iota(4));
  EXPECT_EQ(s.frames, 40);
  EXPECT_EQ(s.frame_rows, 40);

  // 3. Between batches: the client is frozen while batch 7 commits (window 1: batch 8 waits for
  // its acknowledgement, so nothing else is in flight), the commit ends, then the server is
  // killed while idle.
  ++generation;
  server = StartServer(db, partition, log(), 150);
  ASSERT_TRUE(WaitUntilUp(tmp, partition)) << ReadFile(log());
  {
    ChildProcess client(BinPath("cdkf"), SubmitArgs(partition, {"--resume", "1"}), "", "");
    ASSERT_TRUE(server->WaitForLog("inside the commit of batch 7 of run 1", 30s))
        << ReadFile(log());
    ::kill(client.pid(), SIGSTOP);
    std::this_thread::sleep_for(600ms);  // batch 7's commit finishes; nothing else arrives
    EXPECT_EQ(server->Signal(SIGKILL), 128 + SIGKILL);
  }
  s = Inspect(db, 1);
  EXPECT_EQ(s.integrity, "ok");
  EXPECT_EQ(s.status, "running");  // until a server opens the file again
  EXPECT_EQ(s.frames, 80);
  EXPECT_EQ(s.batches, Iota(8));
  EXPECT_EQ(s.frame_rows, 80);

  // 4. Restarted: the run is interrupted, the resume completes it, and it equals the reference.
  ++generation;
  server = StartServer(db, partition, log());
  ASSERT_TRUE(WaitUntilUp(tmp, partition)) << ReadFile(log());
  std::string out, err;
  ASSERT_EQ(Cdkf(tmp, SubmitArgs(partition, {"--resume", "1"}), &out, &err), 0) << err;
  EXPECT_NE(err.find("resuming run 1 after " + std::to_string(s.frames) + " committed frames"),
            std::string::npos)
      << err;
  s = Inspect(db, 1);
  EXPECT_EQ(s.integrity, "ok");
  EXPECT_EQ(s.status, "complete");
  EXPECT_EQ(s.frames, 120);
  ExpectEqualsReference(tmp, partition, 1);
  // A resume of other data is refused before anything is sent.
  EXPECT_NE(Cdkf(tmp, SubmitArgs(partition, {"--resume", "1"}), nullptr, &err), 0);
  EXPECT_NE(err.find("complete"), std::string::npos) << err;
  EXPECT_EQ(server->Signal(SIGTERM), 0);
}

TEST(ServerCrashTest, AFullDiskFailsTheRunLoudlyAndResumeFinishesItWhenThereIsRoom) {
  Uninterrupted();
  TempDir tmp;
  // Measured: an empty database takes about 316 KB with its WAL and shared memory, the whole
  // sample run about 623 KB; 448 KB leaves room for part of the run, whatever the checkpoints.
  Tmpfs disk(tmp.File("disk"), "448k");
  if (!disk.ok()) GTEST_SKIP() << "cannot mount a small tmpfs here (" << disk.why() << ")";
  const std::string partition = Partition("full");
  const std::string db = tmp.File("disk/cdkf.sqlite");
  auto server = StartServer(db, partition, tmp.File("server.log"));
  ASSERT_TRUE(WaitUntilUp(tmp, partition));
  std::string out, err;
  EXPECT_EQ(Cdkf(tmp, SubmitArgs(partition, {"--name", "full"}), &out, &err), 4) << err;
  EXPECT_NE(err.find("database or disk is full"), std::string::npos) << err;
  // The server is still up; the run is failed, with part of its frames, and says why.
  EXPECT_EQ(Cdkf(tmp, {"status", "--partition", partition}, &out, &err), 0) << err;
  EXPECT_EQ(Cdkf(tmp, {"runs", "--json", "--partition", partition}, &out, &err), 0) << err;
  const json runs = json::parse(out)["runs"];
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["status"], "failed");
  const int64_t frames = runs[0]["frames"].get<int64_t>();
  EXPECT_GT(frames, 0);
  EXPECT_LT(frames, 120);
  EXPECT_EQ(Cdkf(tmp, {"summary", "1", "--json", "--partition", partition}, &out, &err), 0) << err;
  EXPECT_NE(out.find("database or disk is full"), std::string::npos) << out;
  DbState s = Inspect(db, 1);
  EXPECT_EQ(s.integrity, "ok");
  EXPECT_EQ(s.frames, frames);
  EXPECT_EQ(s.frame_rows, frames);

  ASSERT_TRUE(disk.Resize("64m"));
  ASSERT_EQ(Cdkf(tmp, SubmitArgs(partition, {"--resume", "1"}), &out, &err), 0) << err;
  EXPECT_EQ(Inspect(db, 1).status, "complete");
  ExpectEqualsReference(tmp, partition, 1);
  EXPECT_EQ(server->Signal(SIGTERM), 0);
}

// chattr +i makes a file refuse writes even through descriptors already open, even for root.
bool SetImmutable(const std::string& path, bool on) {
  const std::string cmd =
      std::string("chattr ") + (on ? "+i" : "-i") + " '" + path + "' 2>/dev/null";
  return std::system(cmd.c_str()) == 0;
}

TEST(ServerCrashTest, ReadOnlyDatabaseFilesGiveAClearErrorAndNothingClaimsToBeComplete) {
  Uninterrupted();
  TempDir tmp;
  const std::string partition = Partition("readonly");
  const std::string db = tmp.File("cdkf.sqlite");
  {  // create the database
    auto server = StartServer(db, partition, tmp.File("server-0.log"));
    EXPECT_TRUE(WaitUntilUp(tmp, partition));
    EXPECT_EQ(server->Signal(SIGTERM), 0);
  }
  if (!SetImmutable(db, true)) GTEST_SKIP() << "chattr +i is not supported on " << tmp.path();
  {  // a read-only database file: the server refuses to start and says why
    ChildProcess server(BinPath("cdkf-server"), {"--db", db, "--partition", partition}, "",
                        tmp.File("server-1.log"));
    EXPECT_EQ(server.Wait(30s), 1);
    EXPECT_NE(ReadFile(tmp.File("server-1.log")).find("the database file is read-only"),
              std::string::npos)
        << ReadFile(tmp.File("server-1.log"));
  }
  ASSERT_TRUE(SetImmutable(db, false));

  // The files turn read-only in the middle of a commit.
  auto server = StartServer(db, partition, tmp.File("server-2.log"), 200);
  ASSERT_TRUE(WaitUntilUp(tmp, partition));
  {
    std::string out, err;
    ChildProcess client(BinPath("cdkf"), SubmitArgs(partition, {"--name", "readonly"}),
                        tmp.File("client.out"), tmp.File("client.err"));
    ASSERT_TRUE(server->WaitForLog("inside the commit of batch 3 of run 1", 30s));
    ASSERT_TRUE(SetImmutable(db, true));
    ASSERT_TRUE(SetImmutable(db + "-wal", true));
    EXPECT_EQ(client.Wait(60s), 4);
    err = ReadFile(tmp.File("client.err"));
    EXPECT_NE(err.find("commit batch 3 of run 1"), std::string::npos) << err;
    EXPECT_NE(err.find("SQLite code"), std::string::npos) << err;
    // The server answers; the run is not complete.
    EXPECT_EQ(Cdkf(tmp, {"runs", "--json", "--partition", partition}, &out, &err), 0) << err;
    const json runs = json::parse(out)["runs"];
    ASSERT_EQ(runs.size(), 1u);
    EXPECT_NE(runs[0]["status"], "complete");
    EXPECT_EQ(runs[0]["frames"], 30);
  }
  EXPECT_EQ(server->Signal(SIGTERM), 0);
  ASSERT_TRUE(SetImmutable(db, false));
  ASSERT_TRUE(SetImmutable(db + "-wal", false));
  DbState s = Inspect(db, 1);
  EXPECT_EQ(s.integrity, "ok");
  EXPECT_EQ(s.batches, Iota(3));

  server = StartServer(db, partition, tmp.File("server-3.log"));
  ASSERT_TRUE(WaitUntilUp(tmp, partition));
  std::string out, err;
  ASSERT_EQ(Cdkf(tmp, SubmitArgs(partition, {"--resume", "1"}), &out, &err), 0) << err;
  ExpectEqualsReference(tmp, partition, 1);
  EXPECT_EQ(server->Signal(SIGTERM), 0);
}

}  // namespace
}  // namespace cdkf::client
