// Client partitions against the real cdkf-server (issue 18): with --client-partitions every
// client is in the partition "<partition>/<identity>" (cdkf --identity), the server answers it
// there, and a run belongs to the identity that began it. Without DDS Security (these tests) the
// identity is whatever a process claims, so what is checked here is the mechanism: who may change
// a run, where replies go, what --private-runs shows. tests/security/ checks that the grants make
// the identity authenticated.
#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cdkf/protocol/wire_frames.h"
#include "rpc.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

std::unique_ptr<Session> Connect(const std::string& partition, const std::string& identity,
                                 int timeout_ms = 10000) {
  return testing::TestSession(
      identity.empty() ? partition : transport::ClientPartition(partition, identity), timeout_ms);
}

protocol::BeginRunRequest Begin(const std::string& name) {
  protocol::BeginRunRequest b;
  b.name = name;
  b.preset = "ab3dmot";
  return b;
}

void ExpectRefused(const Status& s, const std::string& expect) {
  EXPECT_FALSE(s.ok()) << "accepted; expected a refusal with '" << expect << "'";
  EXPECT_NE(s.message().find(expect), std::string::npos) << s.message();
}

class ClientPartitionsTest : public ::testing::Test {
 protected:
  const std::string partition_ = "cdkf-idp-" + std::to_string(::getpid());
  testing::TempDir tmp_;
};

// A run belongs to its identity: another process of that identity changes it without the
// credential; another identity cannot, not even with the credential.
TEST_F(ClientPartitionsTest, TheIdentityOwnsItsRunsAndTheCredentialDoesNotStandInForIt) {
  testing::ServerProcess server(tmp_.File("cdkf.sqlite"), partition_,
                                {"--client-partitions", "--max-runs-per-client", "1"});
  std::unique_ptr<Session> alice = Connect(partition_, "alice");
  std::unique_ptr<Session> bob = Connect(partition_, "bob");
  ASSERT_TRUE(alice && bob);
  const std::vector<transport::Frame> frames = testing::SampleWireFrames();
  std::vector<transport::FrameBatch> batches = protocol::CutIntoBatches(frames, 10, 0, 0);

  Result<protocol::BeginRunReply> run = alice->Ask(Begin("alice's"));
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  ASSERT_FALSE(run->credential.empty());
  for (auto& b : batches) b.run_id = run->run_id;

  // Bob, even holding alice's credential, changes nothing.
  protocol::AbortRequest abort{run->run_id, "bob was here", run->credential};
  ExpectRefused(bob->Ask(abort).status(), "belongs to identity 'alice'");
  ExpectRefused(bob->Ask(protocol::EndRunRequest{run->run_id, run->credential}).status(),
                "only that identity may change it");
  ExpectRefused(bob->Stream({batches[0]}, 1, [](const protocol::BatchAck&, size_t) {}),
                "belongs to identity 'alice'");
  ExpectRefused(bob->Ask(protocol::ResumeRequest{run->run_id, run->credential}).status(),
                "belongs to identity 'alice'");

  // A second process of alice's identity streams, without the credential, and ends the run.
  std::unique_ptr<Session> alice2 = Connect(partition_, "alice");
  ASSERT_TRUE(alice2);
  // Runs in progress count per identity: alice's second process shares her limit, bob has his.
  ExpectRefused(alice2->Ask(Begin("alice's second")).status(), "the limit per client is 1");
  Result<protocol::BeginRunReply> bobs = bob->Ask(Begin("bob's"));
  EXPECT_TRUE(bobs.ok()) << bobs.status().ToString();
  ASSERT_TRUE(alice2->Stream(batches, 4, [](const protocol::BatchAck&, size_t) {}).ok());
  Result<protocol::EndRunReply> end = alice2->Ask(protocol::EndRunRequest{run->run_id, ""});
  ASSERT_TRUE(end.ok()) << end.status().ToString();
  EXPECT_EQ(end->frames, static_cast<int64_t>(frames.size()));
  EXPECT_EQ(server.Stop(), 0);
}

// Replies go to the requester's partition only; a plain-partition client gets no answer.
TEST_F(ClientPartitionsTest, RepliesReachOnlyTheRequestersPartition) {
  testing::ServerProcess server(tmp_.File("cdkf.sqlite"), partition_, {"--client-partitions"});
  transport::DdsConfig bob_dds;
  bob_dds.partition = transport::ClientPartition(partition_, "bob");
  Result<transport::Participant> bob = transport::Participant::Create(bob_dds);
  ASSERT_TRUE(bob.ok()) << bob.status().ToString();
  Result<transport::Reader<transport::Reply>> bob_replies =
      transport::Reader<transport::Reply>::Create(*bob);
  ASSERT_TRUE(bob_replies.ok());
  ASSERT_TRUE(bob_replies->WaitForWriters(1, std::chrono::seconds(10)).ok())
      << "the server made no reply writer in bob's partition";

  std::unique_ptr<Session> alice = Connect(partition_, "alice");
  ASSERT_TRUE(alice);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(alice->Ask(protocol::StatusRequest{}).ok());
  ASSERT_TRUE(alice->Ask(Begin("alice's")).ok());
  Result<transport::TakeResult<transport::Reply>> overheard =
      bob_replies->Take(16, std::chrono::milliseconds(500));
  ASSERT_TRUE(overheard.ok());
  EXPECT_TRUE(overheard->samples.empty())
      << overheard->samples.size() << " of alice's replies reached bob's partition";

  // A client in the base partition (no --identity) is not served.
  std::unique_ptr<Session> plain = Connect(partition_, "", 1500);
  ASSERT_TRUE(plain);
  Result<protocol::StatusReply> none = plain->Ask(protocol::StatusRequest{});
  ExpectRefused(none.status(), "answers only clients with --identity");
  EXPECT_EQ(server.Stop(), 0);
}

// --private-runs: a client lists and reads only its own runs; another's is "no run".
TEST_F(ClientPartitionsTest, PrivateRunsShowEachIdentityOnlyItsOwn) {
  testing::ServerProcess server(tmp_.File("cdkf.sqlite"), partition_,
                                {"--client-partitions", "--private-runs"});
  std::unique_ptr<Session> alice = Connect(partition_, "alice");
  std::unique_ptr<Session> bob = Connect(partition_, "bob");
  ASSERT_TRUE(alice && bob);
  Result<protocol::BeginRunReply> a = alice->Ask(Begin("alice's"));
  Result<protocol::BeginRunReply> b = bob->Ask(Begin("bob's"));
  ASSERT_TRUE(a.ok() && b.ok());
  Result<protocol::QueryRunsReply> alice_runs = alice->Ask(protocol::QueryRunsRequest{});
  ASSERT_TRUE(alice_runs.ok()) << alice_runs.status().ToString();
  ASSERT_EQ(alice_runs->runs.size(), 1u);
  EXPECT_EQ(alice_runs->runs[0].id, a->run_id);
  Result<protocol::SummaryReply> mine = alice->Ask(protocol::SummaryRequest{a->run_id});
  EXPECT_TRUE(mine.ok()) << mine.status().ToString();
  // Bob's run looks to alice exactly like a run that does not exist.
  const Status theirs = alice->Ask(protocol::SummaryRequest{b->run_id}).status();
  const Status missing = alice->Ask(protocol::SummaryRequest{9999}).status();
  ExpectRefused(theirs, "no run with id " + std::to_string(b->run_id));
  EXPECT_EQ(theirs.code(), missing.code());
  ExpectRefused(alice->Ask(protocol::TracksRequest{b->run_id, "0000", -1}).status(),
                "no run with id");
  EXPECT_EQ(server.Stop(), 0);
}

// Issue 29, item 11: abort and resume of another identity's private run told its status ("the
// run is complete", "belongs to identity ..."). They are answered word for word as for a run that
// does not exist, whatever the run's state.
TEST_F(ClientPartitionsTest, AbortAndResumeOfAnotherIdentitysPrivateRunAnswerAsForNoRun) {
  testing::ServerProcess server(tmp_.File("cdkf.sqlite"), partition_,
                                {"--client-partitions", "--private-runs"});
  std::unique_ptr<Session> alice = Connect(partition_, "alice");
  std::unique_ptr<Session> bob = Connect(partition_, "bob");
  ASSERT_TRUE(alice && bob);
  Result<protocol::BeginRunReply> running = bob->Ask(Begin("bob's running"));
  Result<protocol::BeginRunReply> ended = bob->Ask(Begin("bob's ended"));
  ASSERT_TRUE(running.ok() && ended.ok());
  ASSERT_TRUE(bob->Ask(protocol::EndRunRequest{ended->run_id, ""}).ok());
  const int64_t missing = 9999;
  // The answer for `run` with its id written as the missing one's.
  auto as_missing = [&](const Status& s, int64_t run) {
    std::string m = s.message();
    const std::string id = std::to_string(run);
    for (size_t at = m.find(id); at != std::string::npos; at = m.find(id, at + 1)) {
      m.replace(at, id.size(), std::to_string(missing));
    }
    return std::make_pair(s.code(), m);
  };
  const Status abort_missing = alice->Ask(protocol::AbortRequest{missing, "x", ""}).status();
  const Status resume_missing = alice->Ask(protocol::ResumeRequest{missing, ""}).status();
  ASSERT_FALSE(abort_missing.ok());
  EXPECT_NE(abort_missing.message().find("no run with id 9999"), std::string::npos)
      << abort_missing.message();
  for (const int64_t run : {running->run_id, ended->run_id}) {
    const Status abort = alice->Ask(protocol::AbortRequest{run, "x", ""}).status();
    const Status resume = alice->Ask(protocol::ResumeRequest{run, ""}).status();
    EXPECT_EQ(as_missing(abort, run), as_missing(abort_missing, missing)) << abort.message();
    EXPECT_EQ(as_missing(resume, run), as_missing(resume_missing, missing)) << resume.message();
  }
  // Bob's runs are untouched, and his own abort still works.
  EXPECT_TRUE(bob->Ask(protocol::AbortRequest{running->run_id, "done", ""}).ok());
  EXPECT_EQ(server.Stop(), 0);
}

// The server's options are checked together, and cdkf checks --identity before it connects.
TEST_F(ClientPartitionsTest, OptionsAreChecked) {
  std::string out;
  EXPECT_EQ(support::Shell(testing::BinPath("cdkf-server") + " --db " + tmp_.File("x.sqlite") +
                               " --private-runs 2>&1",
                           &out),
            2);
  EXPECT_NE(out.find("--private-runs needs --client-partitions"), std::string::npos) << out;
  EXPECT_EQ(testing::RunBinary("status --identity 'a*b' --timeout 500", &out), 2);
  EXPECT_NE(out.find("--identity: 'a*b' is not an identity"), std::string::npos) << out;
}

}  // namespace
}  // namespace cdkf::client
