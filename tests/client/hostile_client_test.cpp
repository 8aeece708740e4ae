// A hostile client against the real cdkf-server (issue 18): a second client process on the same
// host and partition, speaking DDS through the project's transport, tries to abort, end, feed and
// resume a victim's run, and to make the server do unbounded work. Every attempt is refused with
// a clear error; the victim's run completes with exactly its own frames and the evaluation of an
// undisturbed run of the same data; the server's memory stays under a stated bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/dataset/kitti_io.h"
#include "cdkf/protocol/wire_frames.h"
#include "cdkf/support/proc.h"
#include "rpc.h"
#include "sample_submission.h"
#include "server_process.h"
#include "test_env.h"

namespace cdkf::client {
namespace {

using nlohmann::json;

// The server's resident memory may not pass this after every attack [kB]: the attacks would
// cost gigabytes without their limits (issue 18: 5.5 GB for far-apart frame indices, 1.6 GB for
// 100,000 ground-truth boxes).
constexpr long kMemoryBoundKb = 400 * 1024;

transport::Frame OneBoxFrame(const std::string& sequence, int frame) {
  transport::Frame f;
  f.sequence = sequence;
  f.frame = frame;
  transport::AgentFrame a;
  a.agent = "ego";
  a.ego_T_agent = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  a.detections.push_back({Box3D{10, -1, 5, 4, 1.8, 1.5, 0}, 0.9, 2});
  f.agents.push_back(a);
  return f;
}

protocol::BeginRunRequest Begin(const std::string& name) {
  protocol::BeginRunRequest b;
  b.name = name;
  b.preset = "ab3dmot";
  return b;
}

// The overall and per-sequence metrics of an evaluation document.
json Metrics(const std::string& evaluation) {
  json e = json::parse(evaluation);
  return {{"overall", e["overall"]}, {"per_sequence", e["per_sequence"]}};
}

void ExpectRefused(const Status& s, const std::string& expect) {
  EXPECT_FALSE(s.ok()) << "accepted; expected a refusal with '" << expect << "'";
  EXPECT_NE(s.message().find(expect), std::string::npos) << s.message();
}

TEST(HostileClientTest, AnotherClientCannotChangeARunOrMakeTheServerDoUnboundedWork) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-hostile-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition,
                                {"--max-runs", "16", "--max-runs-per-client", "4"});
  std::unique_ptr<Session> victim = testing::TestSession(partition);
  std::unique_ptr<Session> attacker = testing::TestSession(partition);
  ASSERT_TRUE(victim && attacker);
  const std::vector<transport::Frame> frames = testing::SampleWireFrames();
  const size_t half = frames.size() / 2;

  // The reference: the same data, undisturbed.
  Result<protocol::BeginRunReply> ref = victim->Ask(Begin("reference"));
  ASSERT_TRUE(ref.ok()) << ref.status().ToString();
  ASSERT_TRUE(victim
                  ->Stream(protocol::CutIntoBatches(frames, 10, 0, ref->run_id), 4,
                           [](const protocol::BatchAck&, size_t) {})
                  .ok());
  Result<protocol::EndRunReply> reference = victim->Ask(protocol::EndRunRequest{ref->run_id});
  ASSERT_TRUE(reference.ok()) << reference.status().ToString();

  // An eavesdropper on the partition (no DDS Security): it reads every reply, so it learns the
  // victim's client id.
  transport::DdsConfig dds;
  dds.partition = partition;
  Result<transport::Participant> spy = transport::Participant::Create(dds);
  ASSERT_TRUE(spy.ok()) << spy.status().ToString();
  Result<transport::Reader<transport::Reply>> overheard =
      transport::Reader<transport::Reply>::Create(*spy);
  Result<transport::Writer<transport::FrameBatch>> forger =
      transport::Writer<transport::FrameBatch>::Create(*spy);
  ASSERT_TRUE(overheard.ok() && forger.ok());
  ASSERT_TRUE(overheard->WaitForWriters(1, std::chrono::seconds(10)).ok());
  ASSERT_TRUE(forger->WaitForReaders(1, std::chrono::seconds(10)).ok());

  // The victim's run, half streamed.
  Result<protocol::BeginRunReply> begun = victim->Ask(Begin("victim"));
  ASSERT_TRUE(begun.ok());
  const int64_t run = begun->run_id;
  EXPECT_EQ(begun->credential.size(), 32u) << "128 bits as hex";
  std::vector<transport::FrameBatch> batches = protocol::CutIntoBatches(frames, 10, 0, run);
  const size_t first_half = half / 10;
  ASSERT_TRUE(victim
                  ->Stream(std::vector<transport::FrameBatch>(batches.begin(),
                                                              batches.begin() + first_half),
                           2, [](const protocol::BatchAck&, size_t) {})
                  .ok());

  // The eavesdropper copies the victim's client id into a batch of its own: still refused, since
  // the owner is the DDS participant that wrote the batch, not the client id it claims.
  std::string victim_id;
  for (int tries = 0; tries < 50 && victim_id.empty(); ++tries) {
    Result<transport::TakeResult<transport::Reply>> got =
        overheard->Take(64, std::chrono::milliseconds(100));
    if (!got.ok()) continue;
    for (const transport::Reply& r : got->samples)
      if (r.run_id == run && r.code == 0) victim_id = r.client_id;
  }
  ASSERT_FALSE(victim_id.empty()) << "the eavesdropper read no reply of the victim";
  transport::FrameBatch impostor = batches[first_half];
  impostor.client_id = victim_id;
  impostor.request_id = 987654321;
  ASSERT_TRUE(forger->Write(impostor).ok());
  std::string impostor_error;
  for (int tries = 0; tries < 50 && impostor_error.empty(); ++tries) {
    Result<transport::TakeResult<transport::Reply>> got =
        overheard->Take(64, std::chrono::milliseconds(100));
    if (!got.ok()) continue;
    for (const transport::Reply& r : got->samples)
      if (r.request_id == impostor.request_id)
        impostor_error = r.code == 0 ? "ACCEPTED" : r.message;
  }
  EXPECT_NE(impostor_error.find("belongs to another client"), std::string::npos) << impostor_error;

  // Run ownership: abort, end, resume, feed.
  ExpectRefused(attacker->Ask(protocol::AbortRequest{run, "mine now", ""}).status(),
                "belongs to another client");
  ExpectRefused(attacker->Ask(protocol::EndRunRequest{run, ""}).status(),
                "belongs to another client");
  ExpectRefused(attacker->Ask(protocol::ResumeRequest{run, ""}).status(),
                "belongs to another client");
  ExpectRefused(attacker->Ask(protocol::ResumeRequest{run, std::string(32, 'a')}).status(),
                "not its credential");
  // The victim's next batch, sent first by the attacker with the same number.
  ExpectRefused(
      attacker->Stream({batches[first_half]}, 1, [](const protocol::BatchAck&, size_t) {}),
      "belongs to another client");

  // Bounded work: a frame index far from 0 in many sequences (the evaluation used to allocate
  // per index), too much ground truth, a negative batch number, names.
  Result<protocol::BeginRunReply> far = attacker->Ask(Begin("far-apart"));
  ASSERT_TRUE(far.ok()) << far.status().ToString();
  std::vector<transport::Frame> sparse;
  for (int s = 0; s < 16; ++s) sparse.push_back(OneBoxFrame("s" + std::to_string(s), 999999));
  ASSERT_TRUE(attacker
                  ->Stream(protocol::CutIntoBatches(sparse, 16, 0, far->run_id), 1,
                           [](const protocol::BatchAck&, size_t) {})
                  .ok());
  ASSERT_TRUE(attacker->Ask(protocol::EndRunRequest{far->run_id}).ok());
  Result<protocol::BeginRunReply> heavy = attacker->Ask(Begin("heavy"));
  ASSERT_TRUE(heavy.ok());
  transport::Frame gt = OneBoxFrame("0000", 0);
  gt.has_ground_truth = true;
  gt.ground_truth.assign(100000, transport::GtBox{Box3D{10, -1, 5, 4, 1.8, 1.5, 0}, 1, "Car"});
  ExpectRefused(attacker->Stream(protocol::CutIntoBatches({gt}, 1, 0, heavy->run_id), 1,
                                 [](const protocol::BatchAck&, size_t) {}),
                "ground_truth: 100000 boxes, the limit is 1000");
  ExpectRefused(
      attacker->Stream(protocol::CutIntoBatches({OneBoxFrame("0000", 0)}, 1, -1, heavy->run_id), 1,
                       [](const protocol::BatchAck&, size_t) {}),
      "batch numbers start at 0");
  transport::Frame tiny = OneBoxFrame("0000", 0);
  tiny.agents[0].detections[0].box.l = 3e-7;
  ExpectRefused(attacker->Stream(protocol::CutIntoBatches({tiny}, 1, 0, heavy->run_id), 1,
                                 [](const protocol::BatchAck&, size_t) {}),
                "is below 1e-06 m");
  ExpectRefused(attacker->Ask(Begin("a\x1b[2Jcleared")).status(), "control character 0x1b");
  ExpectRefused(attacker->Ask(Begin(std::string(300000, 'n'))).status(),
                "name: 300000 bytes, the limit is 256");

  // One client cannot take every slot: it has heavy in progress and gets 3 more, then no more;
  // the victim still begins a run.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(attacker->Ask(Begin("flood")).ok()) << i;
  ExpectRefused(attacker->Ask(Begin("flood")).status(), "the limit per client is 4");
  Result<protocol::BeginRunReply> other = victim->Ask(Begin("victim-2"));
  ASSERT_TRUE(other.ok()) << other.status().ToString();
  ASSERT_TRUE(victim->Ask(protocol::AbortRequest{other->run_id, "not needed", ""}).ok());

  // The victim finishes: its own frames only, the undisturbed evaluation.
  ASSERT_TRUE(
      victim
          ->Stream(std::vector<transport::FrameBatch>(batches.begin() + first_half, batches.end()),
                   2, [](const protocol::BatchAck&, size_t) {})
          .ok());
  Result<protocol::EndRunReply> ended = victim->Ask(protocol::EndRunRequest{run});
  ASSERT_TRUE(ended.ok()) << ended.status().ToString();
  EXPECT_EQ(ended->frames, static_cast<int64_t>(frames.size()));
  EXPECT_EQ(Metrics(ended->evaluation_json), Metrics(reference->evaluation_json));
  EXPECT_LT(support::ProcStatusKb(server.pid(), "VmHWM"), kMemoryBoundKb);
}

// The load variant: 8 well-behaved clients submit the sample while 2 abusive ones flood BeginRun
// and send oversized batches. The well-behaved runs all complete with their own frames and the
// undisturbed evaluation; the abusive clients get refusals; the server's memory stays bounded.
// Prints the well-behaved clients' batch latency and the server's memory peak (not asserted).
TEST(HostileClientTest, WellBehavedClientsFinishWhileAbusiveOnesFlood) {
  testing::TempDir tmp;
  const std::string partition = "cdkf-flood-" + std::to_string(::getpid());
  testing::ServerProcess server(tmp.File("cdkf.sqlite"), partition,
                                {"--max-runs", "64", "--max-runs-per-client", "4"});
  const std::vector<transport::Frame> frames = testing::SampleWireFrames();
  std::unique_ptr<Session> first = testing::TestSession(partition);
  ASSERT_TRUE(first);
  Result<protocol::BeginRunReply> ref = first->Ask(Begin("reference"));
  ASSERT_TRUE(ref.ok());
  ASSERT_TRUE(first
                  ->Stream(protocol::CutIntoBatches(frames, 10, 0, ref->run_id), 4,
                           [](const protocol::BatchAck&, size_t) {})
                  .ok());
  Result<protocol::EndRunReply> reference = first->Ask(protocol::EndRunRequest{ref->run_id});
  ASSERT_TRUE(reference.ok());

  std::atomic<bool> stop{false};
  std::atomic<int> refused{0}, begun_by_abusers{0};
  std::vector<std::thread> abusers;
  for (int k = 0; k < 2; ++k) {
    abusers.emplace_back([&] {
      std::unique_ptr<Session> s = testing::TestSession(partition);
      if (!s) return;
      transport::Frame big = OneBoxFrame("0000", 0);
      big.agents[0].detections.assign(5000, big.agents[0].detections[0]);
      int64_t last_run = 0;
      while (!stop) {
        Result<protocol::BeginRunReply> b = s->Ask(Begin("flood"));
        if (b.ok()) {
          ++begun_by_abusers;
          last_run = b->run_id;
        } else {
          ++refused;
        }
        if (last_run != 0 && !s->Stream(protocol::CutIntoBatches({big, big}, 2, 0, last_run), 1,
                                        [](const protocol::BatchAck&, size_t) {})
                                  .ok()) {
          ++refused;
        }
      }
    });
  }
  std::vector<std::vector<double>> latency(8);
  std::vector<std::string> evaluations(8), errors(8);
  std::vector<int64_t> committed(8, 0);
  std::vector<std::thread> clients;
  for (int c = 0; c < 8; ++c) {
    clients.emplace_back([&, c] {
      std::unique_ptr<Session> s = testing::TestSession(partition);
      if (!s) return;
      Result<protocol::BeginRunReply> b = s->Ask(Begin("good-" + std::to_string(c)));
      if (!b.ok()) {
        errors[c] = b.status().message();
        return;
      }
      auto sent = std::chrono::steady_clock::now();
      Status st = s->Stream(
          protocol::CutIntoBatches(frames, 10, 0, b->run_id), 1,
          [&](const protocol::BatchAck&, size_t) {
            const auto now = std::chrono::steady_clock::now();
            latency[c].push_back(std::chrono::duration<double, std::milli>(now - sent).count());
            sent = now;
          });
      if (!st.ok()) {
        errors[c] = st.message();
        return;
      }
      Result<protocol::EndRunReply> e = s->Ask(protocol::EndRunRequest{b->run_id});
      if (!e.ok()) {
        errors[c] = e.status().message();
        return;
      }
      evaluations[c] = e->evaluation_json;
      committed[c] = e->frames;
    });
  }
  for (std::thread& t : clients) t.join();
  stop = true;
  for (std::thread& t : abusers) t.join();
  std::vector<double> all;
  for (int c = 0; c < 8; ++c) {
    EXPECT_TRUE(errors[c].empty()) << "client " << c << ": " << errors[c];
    EXPECT_EQ(committed[c], static_cast<int64_t>(frames.size())) << c;
    if (!evaluations[c].empty()) {
      EXPECT_EQ(Metrics(evaluations[c]), Metrics(reference->evaluation_json)) << c;
    }
    all.insert(all.end(), latency[c].begin(), latency[c].end());
  }
  EXPECT_GT(refused.load(), 0) << "the abusive clients were never refused";
  EXPECT_LE(begun_by_abusers.load(), 8) << "4 runs in progress per abusive client at most";
  const long peak_kb = support::ProcStatusKb(server.pid(), "VmHWM");
  EXPECT_LT(peak_kb, kMemoryBoundKb);
  std::sort(all.begin(), all.end());
  if (!all.empty()) {
    std::printf(
        "well-behaved batch latency under the flood: p50 %.2f ms, p99 %.2f ms, max %.2f ms "
        "(%zu batches); abusive requests refused: %d; server VmHWM %ld MB\n",
        all[all.size() / 2], all[std::min(all.size() - 1, all.size() * 99 / 100)], all.back(),
        all.size(), refused.load(), peak_kb / 1024);
  }
}

}  // namespace
}  // namespace cdkf::client
