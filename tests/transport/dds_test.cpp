// Tests of cdkf::transport against real Cyclone DDS on the loopback configuration.
//
// Each test joins its own partition (test name + pid), so tests running concurrently in several
// processes (ctest -j) do not see each other's samples. Readers are created and matched before
// anything is written: the topics are VOLATILE, so a sample written earlier is not delivered.
#include "cdkf/transport/dds.h"

#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <string>
#include <thread>

namespace cdkf::transport {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr seconds kMatchTimeout{10};
constexpr seconds kTakeTimeout{10};

std::string UniquePartition() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::string("cdkf-test-") + info->name() + "-" + std::to_string(::getpid());
}

DdsConfig TestConfig() {
  DdsConfig config;
  config.config_path = DefaultConfigPath();  // loopback even if CYCLONEDDS_URI is set
  config.partition = UniquePartition();
  return config;
}

Participant MakeParticipant(const DdsConfig& config) {
  auto p = Participant::Create(config);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return std::move(p).value();
}

template <typename T>
std::vector<T> TakeAtLeast(Reader<T>& reader, size_t count) {
  std::vector<T> got;
  const auto deadline = std::chrono::steady_clock::now() + kTakeTimeout;
  while (got.size() < count && std::chrono::steady_clock::now() < deadline) {
    auto r = reader.Take(256, seconds(1));
    EXPECT_TRUE(r.ok()) << r.status().ToString();
    if (!r.ok()) break;
    for (auto& s : r->samples) got.push_back(std::move(s));
  }
  return got;
}

FrameBatch RandomBatch(uint32_t seed, int frames, int agents, int detections) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  std::uniform_real_distribution<double> pos(0.1, 6.0);
  auto box = [&] {
    Box3D b;
    b.x = u(rng), b.y = u(rng), b.z = u(rng);
    b.l = pos(rng), b.w = pos(rng), b.h = pos(rng);
    b.yaw = u(rng) / 16.0;
    return b;
  };
  FrameBatch batch;
  batch.client_id = "client-\xc3\xa9-1";  // UTF-8 survives
  batch.request_id = (int64_t{1} << 40) + 7;
  batch.run_id = -3;
  batch.batch = 42;
  for (int f = 0; f < frames; ++f) {
    Frame frame;
    frame.sequence = "00" + std::to_string(f % 21);
    frame.frame = f;
    frame.timestamp = 0.1 * f + 1e-9;
    for (int a = 0; a < agents; ++a) {
      AgentFrame agent;
      agent.agent = a == 0 ? "ego" : "cav" + std::to_string(a);
      for (double& v : agent.ego_T_agent) v = u(rng);
      for (int d = 0; d < detections; ++d) {
        agent.detections.push_back(
            Detection{box(), std::uniform_real_distribution<double>(0, 1)(rng), 1 + d % 3});
      }
      // The other agents' boxes arrive late (an age that crosses the wire bit for bit).
      if (a > 0) agent.age = std::uniform_real_distribution<double>(0, 0.4)(rng);
      frame.agents.push_back(std::move(agent));
    }
    frame.has_ground_truth = f % 2 == 0;
    if (frame.has_ground_truth) {
      for (int g = 0; g < 5; ++g) frame.ground_truth.push_back(GtBox{box(), g, "Car"});
    }
    batch.frames.push_back(std::move(frame));
  }
  return batch;
}

TEST(DdsTest, RequestRoundTripsBetweenParticipants) {
  const DdsConfig config = TestConfig();
  Participant client = MakeParticipant(config);
  Participant server = MakeParticipant(config);
  auto reader = Reader<Request>::Create(server);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto writer = Writer<Request>::Create(client);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  ASSERT_TRUE(writer->WaitForReaders(1, kMatchTimeout).ok());

  Request sent;
  sent.client_id = "cdkf-cli-123";
  sent.request_id = 9'000'000'000LL;
  sent.kind = static_cast<int32_t>(RequestKind::kBeginRun);
  sent.run_id = 17;
  sent.body = R"({"name":"run a","preset":"paper","iou":0.25})";
  ASSERT_TRUE(writer->Write(sent).ok());

  std::vector<Request> got = TakeAtLeast(*reader, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], sent);
}

TEST(DdsTest, ReplyRoundTripsWithEmptyStrings) {
  const DdsConfig config = TestConfig();
  Participant a = MakeParticipant(config);
  Participant b = MakeParticipant(config);
  auto reader = Reader<Reply>::Create(b);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto writer = Writer<Reply>::Create(a);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  ASSERT_TRUE(writer->WaitForReaders(1, kMatchTimeout).ok());

  Reply sent;
  sent.client_id = "c";
  sent.request_id = 5;
  sent.code = 3;
  sent.message = "";
  sent.run_id = -1;
  sent.last_frame_committed = 1234567890123LL;
  sent.body = "";
  ASSERT_TRUE(writer->Write(sent).ok());
  std::vector<Reply> got = TakeAtLeast(*reader, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], sent);
}

TEST(DdsTest, FrameBatchOf64FramesRoundTripsExactly) {
  const DdsConfig config = TestConfig();
  Participant client = MakeParticipant(config);
  Participant server = MakeParticipant(config);
  auto reader = Reader<FrameBatch>::Create(server);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto writer = Writer<FrameBatch>::Create(client);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  ASSERT_TRUE(writer->WaitForReaders(1, kMatchTimeout).ok());

  const FrameBatch sent = RandomBatch(7, 64, 2, 20);
  ASSERT_TRUE(ValidateFrameBatch(sent).ok()) << ValidateFrameBatch(sent).ToString();
  ASSERT_TRUE(writer->Write(sent).ok());
  std::vector<FrameBatch> got = TakeAtLeast(*reader, 1);
  ASSERT_EQ(got.size(), 1u);
  ASSERT_EQ(got[0].frames.size(), 64u);
  ASSERT_EQ(got[0].frames[63].agents.size(), 2u);
  ASSERT_EQ(got[0].frames[63].agents[1].detections.size(), 20u);
  EXPECT_TRUE(got[0] == sent);  // every field, bit-exact doubles
}

TEST(DdsTest, TakeReturnsEmptyAfterTimeoutWhenNothingIsSent) {
  Participant p = MakeParticipant(TestConfig());
  auto reader = Reader<Request>::Create(p);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  const auto start = std::chrono::steady_clock::now();
  auto r = reader->Take(8, milliseconds(200));
  const auto elapsed = std::chrono::steady_clock::now() - start;
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->samples.empty());
  EXPECT_FALSE(r->woken);
  EXPECT_GE(elapsed, milliseconds(190));  // it did wait (no busy return)

  auto poll = reader->Take(8, milliseconds(0));
  ASSERT_TRUE(poll.ok());
  EXPECT_TRUE(poll->samples.empty());
}

TEST(DdsTest, WakeupInterruptsBlockedTake) {
  Participant p = MakeParticipant(TestConfig());
  auto wakeup = Wakeup::Create(p);
  ASSERT_TRUE(wakeup.ok()) << wakeup.status().ToString();
  auto reader = Reader<FrameBatch>::Create(p, &*wakeup);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();

  std::thread trigger([&] {
    std::this_thread::sleep_for(milliseconds(100));
    EXPECT_TRUE(wakeup->Trigger().ok());
  });
  const auto start = std::chrono::steady_clock::now();
  auto r = reader->Take(8, seconds(10));
  const auto elapsed = std::chrono::steady_clock::now() - start;
  trigger.join();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r->woken);
  EXPECT_TRUE(r->samples.empty());
  // Liveness bound, not a speed assertion: without the wakeup Take would block 10 s.
  EXPECT_LT(elapsed, seconds(5));

  // The wakeup latches until Reset.
  auto again = reader->Take(8, seconds(10));
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(again->woken);
  ASSERT_TRUE(wakeup->Reset().ok());
  auto after_reset = reader->Take(8, milliseconds(50));
  ASSERT_TRUE(after_reset.ok());
  EXPECT_FALSE(after_reset->woken);
}

TEST(DdsTest, ThousandReliableRequestsArriveInOrder) {
  const DdsConfig config = TestConfig();
  Participant client = MakeParticipant(config);
  Participant server = MakeParticipant(config);
  auto reader = Reader<Request>::Create(server);
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto writer = Writer<Request>::Create(client);
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  ASSERT_TRUE(writer->WaitForReaders(1, kMatchTimeout).ok());

  constexpr int kCount = 1000;
  for (int i = 0; i < kCount; ++i) {
    Request r;
    r.client_id = "burst";
    r.request_id = i;
    r.kind = static_cast<int32_t>(RequestKind::kStatus);
    ASSERT_TRUE(writer->Write(r).ok()) << "request " << i;
  }
  std::vector<Request> got = TakeAtLeast(*reader, kCount);
  ASSERT_EQ(got.size(), static_cast<size_t>(kCount));
  for (int i = 0; i < kCount; ++i) {
    ASSERT_EQ(got[i].request_id, i) << "at position " << i;
  }
}

TEST(DdsTest, PartitionsAreIsolated) {
  DdsConfig a_config = TestConfig();
  DdsConfig b_config = a_config;
  b_config.partition += "-other";
  Participant a = MakeParticipant(a_config);
  Participant b = MakeParticipant(b_config);
  auto reader = Reader<Request>::Create(b);
  ASSERT_TRUE(reader.ok());
  auto writer = Writer<Request>::Create(a);
  ASSERT_TRUE(writer.ok());
  EXPECT_FALSE(writer->WaitForReaders(1, milliseconds(300)).ok());
  ASSERT_TRUE(writer->Write(Request{}).ok());
  auto r = reader->Take(8, milliseconds(200));
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(r->samples.empty());
}

// Client partitions (cdkf-server --client-partitions): a reader with the pattern "<base>/*" takes
// the samples of every "<base>/<identity>" writer and knows each one's partition and participant.
TEST(DdsTest, PatternReaderTakesEveryClientPartitionAndNamesTheSender) {
  const DdsConfig base = TestConfig();
  DdsConfig alice_config = base, bob_config = base;
  alice_config.partition = ClientPartition(base.partition, "alice");
  bob_config.partition = ClientPartition(base.partition, "bob");
  Participant server = MakeParticipant(base);
  Participant alice = MakeParticipant(alice_config);
  Participant bob = MakeParticipant(bob_config);
  auto reader = Reader<Request>::Create(server, nullptr, "", ClientPartition(base.partition, "*"));
  ASSERT_TRUE(reader.ok()) << reader.status().ToString();
  auto plain = Reader<Request>::Create(server);  // the base partition itself: nobody writes there
  ASSERT_TRUE(plain.ok());
  auto wa = Writer<Request>::Create(alice);
  auto wb = Writer<Request>::Create(bob);
  ASSERT_TRUE(wa.ok() && wb.ok());
  ASSERT_TRUE(wa->WaitForReaders(1, kMatchTimeout).ok());
  ASSERT_TRUE(wb->WaitForReaders(1, kMatchTimeout).ok());
  Request ra, rb;
  ra.client_id = "claims-to-be-bob";  // the sample's claim does not matter
  ra.request_id = 1;
  rb.request_id = 2;
  ASSERT_TRUE(wa->Write(ra).ok());
  ASSERT_TRUE(wb->Write(rb).ok());
  std::map<int64_t, Sender> senders;
  const auto deadline = std::chrono::steady_clock::now() + kTakeTimeout;
  while (senders.size() < 2 && std::chrono::steady_clock::now() < deadline) {
    auto r = reader->Take(8, seconds(1));
    ASSERT_TRUE(r.ok());
    ASSERT_EQ(r->samples.size(), r->senders.size());
    for (size_t i = 0; i < r->samples.size(); ++i)
      senders[r->samples[i].request_id] = r->senders[i];
  }
  ASSERT_EQ(senders.size(), 2u);
  EXPECT_EQ(senders[1].partition, alice_config.partition);
  EXPECT_EQ(senders[2].partition, bob_config.partition);
  EXPECT_EQ(IdentityOfPartition(base.partition, senders[1].partition), "alice");
  EXPECT_EQ(senders[1].participant.size(), 32u);
  EXPECT_NE(senders[1].participant, senders[2].participant);
  auto none = plain->Take(8, milliseconds(200));
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->samples.empty()) << "a client partition leaked into the base partition";
}

// The server creates a reply writer where a client's reply reader appears (DCPSSubscription).
TEST(DdsTest, SubscriptionWatcherReportsNewReadersWithTheirPartitions) {
  const DdsConfig base = TestConfig();
  DdsConfig alice_config = base;
  alice_config.partition = ClientPartition(base.partition, "alice");
  Participant server = MakeParticipant(base);
  auto watcher = SubscriptionWatcher::Create(server);
  ASSERT_TRUE(watcher.ok()) << watcher.status().ToString();
  Participant alice = MakeParticipant(alice_config);
  auto reader = Reader<Reply>::Create(alice);
  ASSERT_TRUE(reader.ok());
  bool seen = false;
  const auto deadline = std::chrono::steady_clock::now() + kTakeTimeout;
  while (!seen && std::chrono::steady_clock::now() < deadline) {
    auto subs = watcher->Take(seconds(1));
    ASSERT_TRUE(subs.ok()) << subs.status().ToString();
    for (const Subscription& s : *subs) {
      seen = seen || (s.topic == "cdkf_Reply" &&
                      s.partitions == std::vector<std::string>{alice_config.partition});
    }
  }
  EXPECT_TRUE(seen);
  // A writer created there now reaches the client.
  auto writer = Writer<Reply>::Create(server, "", alice_config.partition);
  ASSERT_TRUE(writer.ok());
  EXPECT_TRUE(writer->WaitForReaders(1, kMatchTimeout).ok());
  EXPECT_EQ(writer->MatchedReaders(), 1u);
}

TEST(DdsTest, IdentitiesArePlainNamesWithoutPartitionPatterns) {
  EXPECT_TRUE(CheckIdentityName("lab-pc_1.a", "--identity").ok());
  EXPECT_TRUE(CheckIdentityName(std::string(64, 'a'), "--identity").ok());
  for (const std::string bad : {"", "a*", "a?", "a/b", "[ab]", "a b", "caf\xc3\xa9"}) {
    const Status s = CheckIdentityName(bad, "--identity");
    EXPECT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.message().find("--identity: '"), std::string::npos) << s.message();
  }
  EXPECT_FALSE(CheckIdentityName(std::string(65, 'a'), "--identity").ok());
  EXPECT_NE(CheckIdentityName("caf\xc3\xa9", "x").message().find("caf\\xc3\\xa9"),
            std::string::npos);
  EXPECT_EQ(IdentityOfPartition("cdkf", "cdkf/alice"), "alice");
  EXPECT_EQ(IdentityOfPartition("cdkf", "cdkf"), "");
  EXPECT_EQ(IdentityOfPartition("cdkf", "cdkf/"), "");
  EXPECT_EQ(IdentityOfPartition("cdkf", "cdkfx/alice"), "");
  EXPECT_EQ(IdentityOfPartition("cdkf", "cdkf/a/b"), "");
  EXPECT_EQ(IdentityOfPartition("cdkf", "cdkf/*"), "");
  EXPECT_EQ(IdentityOfPartition("cdkf", "other/alice"), "");
}

TEST(DdsTest, InvalidConfigPathIsNamedInError) {
  DdsConfig config = TestConfig();
  config.config_path = "/nonexistent/cdkf-dds-config.xml";
  config.domain = 7;
  auto p = Participant::Create(config);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.status().code(), Status::Code::kNotFound);
  EXPECT_NE(p.status().message().find("/nonexistent/cdkf-dds-config.xml"), std::string::npos)
      << p.status().ToString();
}

TEST(DdsTest, MalformedConfigFileGivesCycloneError) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("cdkf-bad-" + std::to_string(::getpid()) + ".xml"))
          .string();
  { std::ofstream(path) << "<CycloneDDS><Domain><NoSuchElement/></Domain></CycloneDDS>"; }
  DdsConfig config = TestConfig();
  config.config_path = path;
  config.domain = 8;
  auto p = Participant::Create(config);
  std::filesystem::remove(path);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.status().message().find(path), std::string::npos) << p.status().ToString();
}

TEST(DdsTest, SecondConfigForSameDomainIsRefused) {
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("cdkf-copy-" + std::to_string(::getpid()) + ".xml"))
                               .string();
  std::filesystem::copy_file(DefaultConfigPath(), path,
                             std::filesystem::copy_options::overwrite_existing);
  DdsConfig first = TestConfig();
  first.domain = 9;
  Participant p = MakeParticipant(first);
  DdsConfig second = first;
  second.config_path = path;
  auto q = Participant::Create(second);
  std::filesystem::remove(path);
  ASSERT_FALSE(q.ok());
  EXPECT_EQ(q.status().code(), Status::Code::kInvalidArgument);
  EXPECT_NE(q.status().message().find(path), std::string::npos) << q.status().ToString();
}

TEST(DdsTest, ValidateFrameBatchNamesTheBadField) {
  FrameBatch batch = RandomBatch(3, 4, 2, 3);
  EXPECT_TRUE(ValidateFrameBatch(batch).ok());
  batch.frames[2].agents[1].detections[0].box.l = -1.0;
  const Status s = ValidateFrameBatch(batch);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("frames[2].agents[1].detections[0].box"), std::string::npos)
      << s.ToString();
}

// Issue 29: finite but huge values (l = 1e6, sizes of 1e300, a pose 1e300 away) made the tracker
// write NaN and negative sizes; they are refused where they come in, naming the field.
TEST(DdsTest, ValidateFrameBatchRefusesHugeBoxesAndPoses) {
  const auto refused = [](auto change, const std::string& expect) {
    FrameBatch batch = RandomBatch(3, 4, 2, 3);
    change(&batch);
    const Status s = ValidateFrameBatch(batch);
    EXPECT_FALSE(s.ok()) << expect;
    EXPECT_NE(s.message().find(expect), std::string::npos) << s.ToString();
  };
  refused([](FrameBatch* b) { b->frames[1].agents[0].detections[0].box.l = 1e6; },
          "frames[1].agents[0].detections[0].box: box field 'l' is 1e+06 m, beyond the bound");
  refused([](FrameBatch* b) { b->frames[0].agents[1].detections[1].box.h = 1e300; },
          "box field 'h' is 1e+300 m");
  refused([](FrameBatch* b) { b->frames[0].agents[0].detections[0].box.x = -2e7; },
          "box field 'x' is -2e+07 m, beyond the bound of 1e+07 m");
  refused([](FrameBatch* b) { b->frames[2].agents[1].ego_T_agent[3] = 1e300; },
          "frames[2].agents[1].ego_T_agent[3]");
  refused([](FrameBatch* b) { b->frames[3].agents[1].age = -0.1; }, "frames[3].agents[1].age");
  refused([](FrameBatch* b) { b->frames[0].agents[1].age = std::nan(""); },
          "frames[0].agents[1].age");
  refused([](FrameBatch* b) { b->frames[0].agents[1].age = 10.5; },
          "frames[0].agents[1].age: 10.500000 s, must be in [0, 10.000000]");
  FrameBatch at_bounds = RandomBatch(3, 4, 2, 3);
  at_bounds.frames[1].agents[1].age = kMaxAgentAge;
  at_bounds.frames[0].agents[0].detections[0].box = Box3D{1e7, -1e7, 1e7, 1e3, 1e3, 1e-6, 1e3};
  at_bounds.frames[0].agents[0].ego_T_agent[3] = -1e7;
  EXPECT_TRUE(ValidateFrameBatch(at_bounds).ok()) << ValidateFrameBatch(at_bounds).ToString();
}

// Not a test by itself: the echo server that CrossProcessRequestReply runs in a child process
// (this binary, re-executed with CDKF_DDS_ECHO_PARTITION set). Skipped otherwise.
TEST(DdsTest, EchoServerForCrossProcessTest) {
  const char* partition = std::getenv("CDKF_DDS_ECHO_PARTITION");
  if (partition == nullptr) GTEST_SKIP() << "runs only as CrossProcessRequestReply's child";
  DdsConfig config;
  config.config_path = DefaultConfigPath();
  config.partition = partition;
  Participant p = MakeParticipant(config);
  auto requests = Reader<Request>::Create(p);
  ASSERT_TRUE(requests.ok()) << requests.status().ToString();
  auto replies = Writer<Reply>::Create(p);
  ASSERT_TRUE(replies.ok()) << replies.status().ToString();
  ASSERT_TRUE(replies->WaitForReaders(1, seconds(20)).ok());
  const auto deadline = std::chrono::steady_clock::now() + seconds(20);
  while (std::chrono::steady_clock::now() < deadline) {
    auto r = requests->Take(64, milliseconds(200));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    for (const Request& q : r->samples) {
      if (q.kind == static_cast<int32_t>(RequestKind::kAbort)) return;
      Reply reply;
      reply.client_id = q.client_id;
      reply.request_id = q.request_id;
      reply.run_id = q.run_id;
      reply.body = q.body;
      ASSERT_TRUE(replies->Write(reply).ok());
    }
  }
  FAIL() << "no abort request within 20 s";
}

// Request/reply between two processes, so the samples cross the loopback UDP transport (two
// participants of one process are served by Cyclone's in-process delivery instead).
TEST(DdsTest, CrossProcessRequestReply) {
  const DdsConfig config = TestConfig();
  Participant client = MakeParticipant(config);
  auto replies = Reader<Reply>::Create(client);
  ASSERT_TRUE(replies.ok()) << replies.status().ToString();
  auto requests = Writer<Request>::Create(client);
  ASSERT_TRUE(requests.ok()) << requests.status().ToString();

  std::string filter = "--gtest_filter=DdsTest.EchoServerForCrossProcessTest";
  std::string exe = "/proc/self/exe";
  std::string env_var = "CDKF_DDS_ECHO_PARTITION=" + config.partition;
  std::vector<char*> argv = {exe.data(), filter.data(), nullptr};
  std::vector<char*> envp;
  for (char** e = environ; *e != nullptr; ++e) envp.push_back(*e);
  envp.push_back(env_var.data());
  envp.push_back(nullptr);
  const auto start = std::chrono::steady_clock::now();
  pid_t child = 0;
  ASSERT_EQ(posix_spawn(&child, exe.c_str(), nullptr, nullptr, argv.data(), envp.data()), 0);

  const Status matched = requests->WaitForReaders(1, seconds(20));
  const Status matched_back = matched.ok() ? replies->WaitForWriters(1, seconds(20)) : matched;
  const auto discovery = std::chrono::steady_clock::now() - start;
  std::cout << "child start + discovery: "
            << std::chrono::duration_cast<milliseconds>(discovery).count() << " ms\n";
  std::vector<Reply> got;
  if (matched_back.ok()) {
    for (int i = 0; i < 100; ++i) {
      Request q;
      q.client_id = "xproc";
      q.request_id = i;
      q.kind = static_cast<int32_t>(RequestKind::kStatus);
      q.body = "{\"i\":" + std::to_string(i) + "}";
      EXPECT_TRUE(requests->Write(q).ok());
    }
    got = TakeAtLeast(*replies, 100);
  }
  Request stop;
  stop.kind = static_cast<int32_t>(RequestKind::kAbort);
  EXPECT_TRUE(requests->Write(stop).ok());
  int wstatus = 0;
  ASSERT_EQ(waitpid(child, &wstatus, 0), child);
  ASSERT_TRUE(matched.ok()) << matched.ToString();
  ASSERT_TRUE(matched_back.ok()) << matched_back.ToString();
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << "echo child failed";
  ASSERT_EQ(got.size(), 100u);
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(got[i].request_id, i);
    EXPECT_EQ(got[i].client_id, "xproc");
    EXPECT_EQ(got[i].body, "{\"i\":" + std::to_string(i) + "}");
  }
}

}  // namespace
}  // namespace cdkf::transport
