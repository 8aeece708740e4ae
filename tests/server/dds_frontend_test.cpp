// Wire-to-core conversion of the DDS front end: poses, and the rigid-pose check.
#include "cdkf/server/dds_frontend.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <set>
#include <string>
#include <thread>

#include "cdkf/storage/sqlite_run_store.h"
#include "test_env.h"

namespace cdkf::server {
namespace {

transport::FrameBatch OneAgent(const std::array<double, 16>& pose) {
  transport::FrameBatch b;
  transport::Frame f;
  f.sequence = "0000";
  transport::AgentFrame a;
  a.agent = "1";
  a.ego_T_agent = pose;
  a.detections.push_back({Box3D{1.0, -1.0, 0.0, 4.5, 1.9, 1.6, 0.0}, 0.8, 2});
  f.agents.push_back(a);
  b.frames.push_back(f);
  return b;
}

TEST(DdsFrontendTest, RigidPosesPassAndConvertToThePlanarTransform) {
  const double t = 0.3, c = std::cos(t), s = std::sin(t);
  const std::array<double, 16> pose = {c, -s, 0, 5.0, s, c, 0, -2.0, 0, 0, 1, 0, 0, 0, 0, 1};
  const transport::FrameBatch b = OneAgent(pose);
  ASSERT_TRUE(ValidatePoses(b).ok());
  Result<ValidFrames> valid = FramesFromWire(b);
  ASSERT_TRUE(valid.ok()) << valid.status().ToString();
  const std::vector<FrameInput>& in = valid->frames();
  ASSERT_EQ(in.size(), 1u);
  const tracker::PlanarTransform& p = in[0].agents[0].ego_T_agent;
  EXPECT_DOUBLE_EQ(p.tx, 5.0);
  EXPECT_DOUBLE_EQ(p.tz, -2.0);
  EXPECT_NEAR(p.yaw, 0.3, 1e-12);
  // The box moves into the ego frame: (1, 0) turned by 0.3 plus (5, -2).
  const Box3D moved = p.Apply(in[0].agents[0].detections[0].box);
  EXPECT_NEAR(moved.x, 5.0 + c, 1e-12);
  EXPECT_NEAR(moved.z, -2.0 + s, 1e-12);
}

TEST(DdsFrontendTest, NonRigidPoseIsRefusedNamingTheAgent) {
  const std::array<double, 16> scaled = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  Status st = ValidatePoses(OneAgent(scaled));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("frames[0].agents[0] (1).ego_T_agent"), std::string::npos)
      << st.message();
  const std::array<double, 16> tilted = {1, 0, 0, 0, 0, 0.8, -0.6, 0, 0, 0.6, 0.8, 0, 0, 0, 0, 1};
  EXPECT_FALSE(ValidatePoses(OneAgent(tilted)).ok());
}

// A front end on a temp database, serving on a thread of its own from construction to
// destruction (DDS partition `partition` + this process's id).
struct ServingFrontend {
  explicit ServingFrontend(const std::string& partition, int workers = 2) {
    Result<storage::SqliteRunStore> store = storage::SqliteRunStore::Open(tmp.File("cdkf.sqlite"));
    if (!store.ok()) {
      frontend = store.status();
      return;
    }
    service = std::make_unique<TrackingService>(
        std::make_unique<storage::SqliteRunStore>(std::move(*store)), "test");
    options.dds.partition = partition + std::to_string(::getpid());
    options.workers = workers;
    frontend = DdsFrontend::Create(options, service.get());
    if (frontend.ok()) serving = std::thread([this] { (void)(*frontend)->Run(); });
  }
  ~ServingFrontend() {
    if (!serving.joinable()) return;
    (*frontend)->Stop();
    serving.join();
  }
  bool ok() const { return frontend.ok(); }

  testing::TempDir tmp;
  std::unique_ptr<TrackingService> service;
  DdsFrontend::Options options;
  Result<std::unique_ptr<DdsFrontend>> frontend = Status::Internal("not created");
  std::thread serving;
};

// A client resends a request that was not answered in time with the same (client id, request
// id); the server must begin one run for it, not two (seen under load in CI: 9 runs for 8
// clients).
TEST(DdsFrontendTest, AResentBeginRunGetsTheSameRun) {
  ServingFrontend f("cdkf-frontend-");
  ASSERT_TRUE(f.ok()) << f.frontend.status().ToString();
  const DdsFrontend::Options& options = f.options;
  TrackingService& service = *f.service;

  // A client in the same process shares the domain's participant configuration.
  Result<transport::Participant> p = transport::Participant::Create(options.dds);
  ASSERT_TRUE(p.ok());
  auto writer = transport::Writer<transport::Request>::Create(*p);
  auto reader = transport::Reader<transport::Reply>::Create(*p);
  ASSERT_TRUE(writer.ok() && reader.ok());
  ASSERT_TRUE(writer->WaitForReaders(1, std::chrono::seconds(10)).ok());
  ASSERT_TRUE(reader->WaitForWriters(1, std::chrono::seconds(10)).ok());
  transport::Request req;
  req.client_id = "resending-client";
  req.request_id = 7;
  req.kind = static_cast<int32_t>(transport::RequestKind::kBeginRun);
  req.body = R"({"name": "once", "preset": "cdkf"})";
  ASSERT_TRUE(writer->Write(req).ok());
  ASSERT_TRUE(writer->Write(req).ok());  // the resend
  req.request_id = 8;                    // a new request begins a new run
  ASSERT_TRUE(writer->Write(req).ok());
  std::vector<transport::Reply> replies;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (replies.size() < 3 && std::chrono::steady_clock::now() < end) {
    auto got = reader->Take(8, std::chrono::milliseconds(200));
    ASSERT_TRUE(got.ok());
    for (auto& r : got->samples) replies.push_back(r);
  }
  ASSERT_EQ(replies.size(), 3u);
  EXPECT_EQ(replies[0].code, 0) << replies[0].message;
  EXPECT_EQ(replies[0].run_id, replies[1].run_id);
  EXPECT_NE(replies[2].run_id, replies[0].run_id);
  EXPECT_EQ(service.ListRuns()->size(), 2u);
}

// The front end's threads carry their roles' names, so that top -H, ps -L, gdb and perf tell
// the tracking workers, the committer and the evaluator apart.
TEST(DdsFrontendTest, ItsThreadsAreNamedForTheirRoles) {
  std::set<std::string> names;
  // Evaluations run on an executor keyed by run, with as many threads as there are workers.
  const std::set<std::string> expected = {"cdkf-batches",    "cdkf-commit",  "cdkf-evaluate-1",
                                          "cdkf-evaluate-2", "cdkf-track-1", "cdkf-track-2"};
  {
    ServingFrontend f("cdkf-frontend-names-", /*workers=*/2);
    ASSERT_TRUE(f.ok()) << f.frontend.status().ToString();
    names = testing::ThreadNames(expected, std::chrono::seconds(10));
  }
  for (const std::string& e : expected) EXPECT_EQ(names.count(e), 1u) << e;
  // Stopped: the threads are gone with their names.
  EXPECT_EQ(testing::ThreadNames({}, std::chrono::milliseconds(0)).count("cdkf-commit"), 0u);
}

}  // namespace
}  // namespace cdkf::server
