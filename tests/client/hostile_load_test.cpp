// Issue 29, items 3, 4, 8 and 11: hostile and careless participants, each a process of its own
// (tests/client/hostile_peer.cpp) on loopback, against the real cdkf-server, while another user
// submits the committed sample with the real `cdkf submit`. The other user's submit completes
// and is not held up behind the flood or the large runs; the flood's runs give up their slots;
// listings page in the store; a BeginRun sent again with its request key gets its first run.
// Behaviour only: the latencies are printed, not asserted (README, "Limits, faults and resuming a
// run", has the measurements).
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/support/proc.h"
#include "cdkf/support/process.h"
#include "rpc.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// `cdkf submit` of the sample as another user would; returns its exit code, and its seconds in
// *seconds.
int SubmitSample(const std::string& partition, const std::string& name, double* seconds,
                 std::string* out) {
  const std::string sample = CDKF_SAMPLE_DIR;
  const Clock::time_point t0 = Clock::now();
  const int code =
      testing::RunBinary("submit --partition " + partition + " --det ego=" + sample +
                             "/detection/ego --det 1=" + sample + "/detection/1 --labels " +
                             sample + "/label --seqmap " + sample +
                             "/seqmap.txt --preset ab3dmot --name " + name + " --timeout 20000",
                         out);
  *seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return code;
}

// A hostile peer process; its stdout in `out`.
std::unique_ptr<support::ChildProcess> Peer(const std::vector<std::string>& args,
                                            const std::string& out) {
  return std::make_unique<support::ChildProcess>(testing::BinPath("cdkf_hostile_peer"), args, out,
                                                 out);
}

// Waits until `file` holds `text` `times` times; false after `timeout`.
bool WaitForLines(const std::string& file, const std::string& text, int times,
                  std::chrono::seconds timeout) {
  const Clock::time_point until = Clock::now() + timeout;
  while (Clock::now() < until) {
    if (Count(ReadFile(file), text) >= times) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

protocol::BeginRunRequest Begin(const std::string& name, const std::string& key = "") {
  protocol::BeginRunRequest b;
  b.name = name;
  b.preset = "ab3dmot";
  b.request_key = key;
  return b;
}

// Issue 29, item 3: eight processes of 8 BeginRuns each filled --max-runs and every other client
// got "64 runs are in progress" for 600 s. Item 8: one client began about 96 runs a second.
TEST(HostileLoadTest, EightFloodingProcessesDoNotLockOutAnotherClient) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-flood8-" + std::to_string(::getpid());
  testing::ServerProcess server(
      tmp.File("cdkf.sqlite"), partition,
      {"--max-runs", "64", "--max-runs-per-client", "8", "--first-batch-within", "600",
       "--begin-burst", "8", "--begins-per-minute", "1"});
  std::vector<std::unique_ptr<support::ChildProcess>> flood;
  for (int p = 0; p < 8; ++p) {
    flood.push_back(Peer({"flood", partition, "8"}, tmp.File("flood" + std::to_string(p))));
  }
  int begun = 0;
  for (int p = 0; p < 8; ++p) {
    EXPECT_EQ(flood[p]->Wait(std::chrono::seconds(120)), 0) << p;
    begun += Count(ReadFile(tmp.File("flood" + std::to_string(p))), "begun ");
  }
  ASSERT_EQ(begun, 64) << "the flood did not fill the server";

  // Another user still submits: its BeginRun evicts a batchless flood run.
  double seconds = 0;
  std::string out;
  ASSERT_EQ(SubmitSample(partition, "late", &seconds, &out), 0) << out;
  std::printf("sample submit with 64 flood runs in progress: %.2f s\n", seconds);

  std::unique_ptr<Session> s = testing::TestSession(partition);
  ASSERT_TRUE(s);
  protocol::QueryRunsRequest failed;
  failed.listing = true;
  failed.status = "failed";
  Result<protocol::QueryRunsReply> gone = s->Ask(failed);
  ASSERT_TRUE(gone.ok()) << gone.status().ToString();
  ASSERT_EQ(gone->runs.size(), 1u) << "one flood run gave up its slot";
  Result<protocol::SummaryReply> why = s->Ask(protocol::SummaryRequest{gone->runs[0].id});
  ASSERT_TRUE(why.ok());
  EXPECT_NE(why->evaluation_json.find("evicted: the server was at its limit of 64 runs"),
            std::string::npos)
      << why->evaluation_json;

  // The token bucket (8 at once, then one a minute): the ninth BeginRun on is refused with when
  // to retry, whatever became of the first eight (begun, some by evicting, or refused at the
  // limit).
  const std::string fast = tmp.File("fast");
  std::unique_ptr<support::ChildProcess> hurried = Peer({"flood", partition, "12"}, fast);
  EXPECT_EQ(hurried->Wait(std::chrono::seconds(60)), 0);
  const std::string said = ReadFile(fast);
  EXPECT_GE(Count(said, "begun "), 1) << said;
  EXPECT_EQ(Count(said, "this client begins runs too fast: the limit is 1 a minute, 8 at once"), 4)
      << said;
  EXPECT_NE(said.find("--begin-burst); retry in "), std::string::npos) << said;
  EXPECT_EQ(server.Stop(), 0);
}

// Issue 29, item 3: a run that never takes a batch gives its slot back after a short deadline,
// and says so.
TEST(HostileLoadTest, ARunThatNeverTakesABatchIsAbandonedAfterTheFirstBatchDeadline) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-batchless-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition, {"--first-batch-within", "2"});
  std::unique_ptr<support::ChildProcess> flood = Peer({"flood", partition, "3"}, tmp.File("f"));
  ASSERT_EQ(flood->Wait(std::chrono::seconds(60)), 0);
  std::unique_ptr<Session> s = testing::TestSession(partition);
  ASSERT_TRUE(s);
  Result<protocol::StatusReply> st = s->Ask(protocol::StatusRequest{});
  const Clock::time_point until = Clock::now() + std::chrono::seconds(60);
  while (st.ok() && !st->active_runs.empty() && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    st = s->Ask(protocol::StatusRequest{});
  }
  ASSERT_TRUE(st.ok()) << st.status().ToString();
  EXPECT_TRUE(st->active_runs.empty()) << "batchless runs still hold slots";
  Result<protocol::SummaryReply> why = s->Ask(protocol::SummaryRequest{1});
  ASSERT_TRUE(why.ok());
  EXPECT_NE(why->evaluation_json.find("no first batch within"), std::string::npos)
      << why->evaluation_json;
  EXPECT_EQ(server.Stop(), 0);
}

// A client sees the server's reply writer match its reply reader before that writer has matched
// the reader, and DDS drops a reply written in between: on a server busy receiving two hogs'
// batches a `cdkf status` waited its whole timeout for the lost reply, and a sample submit beside
// the hogs took 20.2 s of its 20 s timeout (a CI run of stop 41). Here the server drops the first
// replies to each client participant; the session probes until one is answered, so no request of
// the command waits for a lost reply.
TEST(HostileLoadTest, ARepliesLostBeforeTheServersWriterMatchedCostNoTimeout) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-lost-" + std::to_string(::getpid());
  support::ChildProcess server(testing::BinPath("cdkf-server"),
                               {"--db", tmp.File("cdkf.sqlite"), "--partition", partition}, "",
                               tmp.File("server.log"), {"CDKF_FAULT_DROP_FIRST_REPLIES=2"});
  {
    std::unique_ptr<Session> s = testing::TestSession(partition);  // waits for the server
    ASSERT_TRUE(s);
  }
  constexpr int kTimeoutMs = 8000;
  const Clock::time_point t0 = Clock::now();
  std::string out;
  ASSERT_EQ(
      testing::RunBinary(
          "status --partition " + partition + " --timeout " + std::to_string(kTimeoutMs), &out),
      0)
      << out;
  const double status_s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_LT(status_s, kTimeoutMs / 1000.0) << "a request waited for a lost reply";
  const std::string sample = CDKF_SAMPLE_DIR;
  const Clock::time_point t1 = Clock::now();
  ASSERT_EQ(testing::RunBinary("submit --partition " + partition + " --det ego=" + sample +
                                   "/detection/ego --labels " + sample + "/label --seqmap " +
                                   sample + "/seqmap.txt --preset ab3dmot --name lost --timeout " +
                                   std::to_string(kTimeoutMs),
                               &out),
            0)
      << out;
  const double submit_s = std::chrono::duration<double>(Clock::now() - t1).count();
  EXPECT_LT(submit_s, kTimeoutMs / 1000.0) << "a request waited for a lost reply";
  std::printf("with the first 2 replies to each client dropped: status %.2f s, submit %.2f s\n",
              status_s, submit_s);
  EXPECT_EQ(server.Signal(SIGTERM), 0);
}

// Issue 29, item 4: two clients of 1,000 detections and 1,000 ground-truth boxes a frame held
// both evaluation slots for 75 s, and another user's sample submit took 73 s. Here their
// evaluations are made long by the server's fault injection (10 s each, only for runs of their
// cost), and their batches are real: the sample is tracked and evaluated while they hold the
// workers and the evaluations. Their memory is returned once they end.
TEST(HostileLoadTest, ASmallSubmitIsNotHeldUpByLargeRunsTrackingOrEvaluation) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-hog-" + std::to_string(::getpid());
  support::ChildProcess server(
      testing::BinPath("cdkf-server"), {"--db", tmp.File("cdkf.sqlite"), "--partition", partition},
      "", tmp.File("server.log"),
      {"CDKF_FAULT_EVAL_PAUSE_MS=10000", "CDKF_FAULT_EVAL_PAUSE_MIN_COST=1000000"});
  std::vector<std::unique_ptr<support::ChildProcess>> hogs;
  std::vector<std::string> said;
  for (int h = 0; h < 2; ++h) {
    said.push_back(tmp.File("hog" + std::to_string(h)));
    hogs.push_back(Peer({"hog", partition, "60", "1000", "1000", "5"}, said.back()));
  }
  for (const std::string& f : said) {
    ASSERT_TRUE(WaitForLines(f, "begun ", 1, std::chrono::seconds(60))) << ReadFile(f);
  }
  auto hogs_saying = [&](const std::string& what) {
    int n = 0;
    for (const std::string& f : said) n += Count(ReadFile(f), what) > 0;
    return n;
  };
  // While the hogs' batches are on the workers.
  std::this_thread::sleep_for(std::chrono::seconds(1));
  double during_tracking = 0;
  std::string out;
  ASSERT_EQ(SubmitSample(partition, "small-1", &during_tracking, &out), 0) << out;
  EXPECT_LT(hogs_saying("streamed"), 2) << "the sample waited for the hogs' tracking";

  // While their evaluations run (each 10 s).
  for (const std::string& f : said) {
    ASSERT_TRUE(WaitForLines(f, "streamed ", 1, std::chrono::seconds(300))) << ReadFile(f);
  }
  double during_evaluation = 0;
  ASSERT_EQ(SubmitSample(partition, "small-2", &during_evaluation, &out), 0) << out;
  EXPECT_EQ(hogs_saying("ended"), 0) << "the sample's end waited for a hog's evaluation";

  for (auto& h : hogs) EXPECT_EQ(h->Wait(std::chrono::seconds(300)), 0);
  EXPECT_EQ(hogs_saying("ended"), 2) << ReadFile(said[0]) << ReadFile(said[1]);
  // The ended runs' sessions are dropped and their heap returned.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const long hwm = support::ProcStatusKb(server.pid(), "VmHWM");
  const long rss = support::ProcStatusKb(server.pid(), "VmRSS");
  std::printf(
      "sample submit while 2 large runs track: %.2f s, while they evaluate: %.2f s; "
      "server VmHWM %ld MB, VmRSS after they ended %ld MB\n",
      during_tracking, during_evaluation, hwm / 1024, rss / 1024);
  EXPECT_LT(rss, hwm / 2 + 64 * 1024) << "the large runs' memory was kept after they ended";
  EXPECT_EQ(server.Signal(SIGTERM), 0);
}

// Issue 29, item 8: with 300,000 runs `cdkf runs --limit 5` took 25.5 s and a `cdkf status`
// beside it waited 24.5 s. Runs copied by SQL from one real run; the listing's page comes from
// the store, and status is answered while listings run.
TEST(HostileLoadTest, AListingOfManyRunsIsPagedAndDoesNotHoldUpStatus) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-many-" + std::to_string(::getpid());
  const std::string db = tmp.File("cdkf.sqlite");
  constexpr int kCopies = 20000;
  {
    testing::ServerProcess server(db, partition);
    double seconds = 0;
    std::string out;
    ASSERT_EQ(SubmitSample(partition, "one", &seconds, &out), 0) << out;
    ASSERT_EQ(server.Stop(), 0);
  }
  {
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
    std::unique_ptr<sqlite3, decltype(&sqlite3_close)> h(raw, &sqlite3_close);
    std::string columns;
    sqlite3_stmt* info = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(raw, "PRAGMA table_info(runs)", -1, &info, nullptr), SQLITE_OK);
    while (sqlite3_step(info) == SQLITE_ROW) {
      const std::string name = reinterpret_cast<const char*>(sqlite3_column_text(info, 1));
      if (name != "id") columns += (columns.empty() ? "" : ", ") + name;
    }
    sqlite3_finalize(info);
    const std::string copy =
        "WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n "
        "WHERE i < " +
        std::to_string(kCopies) + ") INSERT INTO runs (" + columns + ") SELECT " + columns +
        " FROM runs, n WHERE runs.id = 1";
    char* error = nullptr;
    ASSERT_EQ(sqlite3_exec(raw, copy.c_str(), nullptr, nullptr, &error), SQLITE_OK)
        << (error ? error : "");
  }
  testing::ServerProcess server(db, partition);
  std::unique_ptr<Session> s = testing::TestSession(partition);
  ASSERT_TRUE(s);
  ASSERT_TRUE(s->Ask(protocol::StatusRequest{}).ok());
  // Listings that scan every run (a condition) beside a status: the status is answered.
  auto scan = std::async(std::launch::async, [&] {
    std::string out;
    const int code = testing::RunBinary(
        "runs --partition " + partition + " --where 'samota>=0' --limit 5 --timeout 60000", &out);
    return std::make_pair(code, out);
  });
  std::string status_out;
  EXPECT_EQ(testing::RunBinary("status --partition " + partition, &status_out), 0) << status_out;
  const std::pair<int, std::string> scanned = scan.get();
  EXPECT_EQ(scanned.first, 0) << scanned.second;

  protocol::QueryRunsRequest page;
  page.listing = true;
  page.sort = "id:desc";
  page.limit = 5;
  Result<protocol::QueryRunsReply> newest = s->Ask(page);
  ASSERT_TRUE(newest.ok()) << newest.status().ToString();
  EXPECT_EQ(newest->total, kCopies + 1);
  ASSERT_EQ(newest->runs.size(), 5u);
  EXPECT_EQ(newest->runs[0].id, kCopies + 1);
  EXPECT_FALSE(newest->metrics[0].empty()) << "the copies carry the evaluation of run 1";
  std::string out;
  EXPECT_EQ(testing::RunBinary("runs --partition " + partition + " --limit 5", &out), 0) << out;
  EXPECT_NE(out.find("one"), std::string::npos) << out;
  EXPECT_EQ(server.Stop(), 0);
}

// Issue 29, item 11: a BeginRun whose reply was lost left a run nobody held the credential of.
// The same request key from the same owner gets the same run and credential; another key, or
// another client with the key, a run of its own.
TEST(HostileLoadTest, ABeginRunSentAgainWithItsRequestKeyGetsTheSameRun) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-rekey-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition);
  std::unique_ptr<Session> me = testing::TestSession(partition);
  std::unique_ptr<Session> other = testing::TestSession(partition);
  ASSERT_TRUE(me && other);
  Result<protocol::BeginRunReply> first = me->Ask(Begin("keyed", "3f2a9c"));
  Result<protocol::BeginRunReply> again = me->Ask(Begin("keyed", "3f2a9c"));  // a new request
  ASSERT_TRUE(first.ok() && again.ok()) << first.status().ToString();
  EXPECT_EQ(again->run_id, first->run_id);
  EXPECT_EQ(again->credential, first->credential);
  Result<protocol::BeginRunReply> second = me->Ask(Begin("keyed", "77d0e1"));
  ASSERT_TRUE(second.ok());
  EXPECT_NE(second->run_id, first->run_id);
  Result<protocol::BeginRunReply> theirs = other->Ask(Begin("keyed", "3f2a9c"));
  ASSERT_TRUE(theirs.ok());
  EXPECT_NE(theirs->run_id, first->run_id) << "another client got this client's run";
  EXPECT_NE(theirs->credential, first->credential);
  Result<protocol::BeginRunReply> unkeyed = me->Ask(Begin("plain"));
  Result<protocol::BeginRunReply> unkeyed2 = me->Ask(Begin("plain"));
  ASSERT_TRUE(unkeyed.ok() && unkeyed2.ok());
  EXPECT_NE(unkeyed->run_id, unkeyed2->run_id) << "without a key every BeginRun is a new run";
  const Status long_key = me->Ask(Begin("keyed", std::string(200, 'k'))).status();
  EXPECT_NE(long_key.message().find("request_key: 200 bytes, the limit is 128"), std::string::npos)
      << long_key.message();
  EXPECT_EQ(server.Stop(), 0);
}

}  // namespace
}  // namespace cdkf::client
