// cdkf_hostile_peer: a hostile or careless DDS participant for the load tests of issue 29
// (tests/client/hostile_load_test.cpp) and for measuring the server under them by hand. It
// speaks the project's protocol through the client's Session, as another process on the host.
//
//   cdkf_hostile_peer flood PARTITION N
//       begins N runs and never sends a batch (one line per BeginRun: "begun RUN" or
//       "refused MESSAGE"), then "done" (its runs stay begun on the server after it exits).
//   cdkf_hostile_peer hog PARTITION FRAMES DETECTIONS GT_BOXES BATCH_FRAMES [SPACING]
//       begins a run and streams FRAMES frames of DETECTIONS detections and GT_BOXES ground-truth
//       boxes each (a static grid of cars SPACING m apart, default 6: below 4 m they overlap,
//       which makes every match dense) in batches of BATCH_FRAMES, then ends it: prints
//       "begun RUN", "streamed SECONDS", "ended SECONDS" (or "failed MESSAGE").
//
// Exit status 0 when every step it was asked for was answered (refusals included), 1 otherwise.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "cdkf/protocol/messages.h"
#include "cdkf/protocol/wire_frames.h"
#include "rpc.h"

namespace {

using cdkf::Result;
using cdkf::Status;
using namespace cdkf;

std::unique_ptr<client::Session> Join(const std::string& partition, int timeout_ms) {
  transport::DdsConfig dds;
  dds.partition = partition;
  Result<std::unique_ptr<client::Session>> s =
      client::Session::Create(dds, std::chrono::milliseconds(timeout_ms), 2);
  if (!s.ok()) {
    std::printf("failed %s\n", s.status().message().c_str());
    return nullptr;
  }
  return std::move(*s);
}

protocol::BeginRunRequest Begin(const std::string& name) {
  protocol::BeginRunRequest b;
  b.name = name;
  b.preset = "ab3dmot";
  return b;
}

int Flood(const std::string& partition, int n) {
  std::unique_ptr<client::Session> s = Join(partition, 10000);
  if (!s) return 1;
  for (int i = 0; i < n; ++i) {
    Result<protocol::BeginRunReply> b = s->Ask(Begin("flood-" + std::to_string(i)));
    if (b.ok()) {
      std::printf("begun %lld\n", static_cast<long long>(b->run_id));
    } else if (b.status().code() == Status::Code::kIoError) {
      std::printf("failed %s\n", b.status().message().c_str());
      return 1;
    } else {
      std::printf("refused %s\n", b.status().message().c_str());
    }
    std::fflush(stdout);
  }
  std::printf("done\n");
  return 0;
}

// A frame of `detections` cars on a grid `spacing` m apart, and `gt` ground-truth boxes on the
// same grid.
transport::Frame GridFrame(int frame, int detections, int gt, double spacing) {
  transport::Frame f;
  f.sequence = "0000";
  f.frame = frame;
  f.timestamp = 0.1 * frame;
  transport::AgentFrame a;
  a.agent = "ego";
  a.ego_T_agent = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  for (int i = 0; i < detections; ++i) {
    a.detections.push_back(
        {Box3D{spacing * (i % 40), spacing * (i / 40), 0, 4, 1.8, 1.5, 0}, 0.9, 2});
  }
  f.agents.push_back(std::move(a));
  f.has_ground_truth = gt > 0;
  for (int i = 0; i < gt; ++i) {
    f.ground_truth.push_back(
        {Box3D{spacing * (i % 40) + 0.1, spacing * (i / 40), 0, 4, 1.8, 1.5, 0}, i + 1, "Car"});
  }
  return f;
}

int Hog(const std::string& partition, int frames, int detections, int gt, int batch_frames,
        double spacing) {
  std::unique_ptr<client::Session> s = Join(partition, 60000);
  if (!s) return 1;
  using Clock = std::chrono::steady_clock;
  Result<protocol::BeginRunReply> b = s->Ask(Begin("hog"));
  if (!b.ok()) {
    std::printf("failed %s\n", b.status().message().c_str());
    return 1;
  }
  std::printf("begun %lld\n", static_cast<long long>(b->run_id));
  std::fflush(stdout);
  std::vector<transport::Frame> all;
  for (int i = 0; i < frames; ++i) all.push_back(GridFrame(i, detections, gt, spacing));
  const Clock::time_point t0 = Clock::now();
  Status streamed = s->Stream(protocol::CutIntoBatches(std::move(all), batch_frames, 0, b->run_id),
                              2, [](const protocol::BatchAck&, size_t) {});
  if (!streamed.ok()) {
    std::printf("failed %s\n", streamed.message().c_str());
    return 1;
  }
  std::printf("streamed %.2f\n", std::chrono::duration<double>(Clock::now() - t0).count());
  std::fflush(stdout);
  const Clock::time_point t1 = Clock::now();
  Result<protocol::EndRunReply> e = s->AskAwaiting(
      protocol::EndRunRequest{b->run_id, b->credential}, protocol::SummaryRequest{b->run_id},
      std::function<Status(const protocol::SummaryReply&)>(
          [](const protocol::SummaryReply&) { return Status::Ok(); }),
      nullptr);
  if (!e.ok()) {
    std::printf("failed %s\n", e.status().message().c_str());
    return 1;
  }
  std::printf("ended %.2f\n", std::chrono::duration<double>(Clock::now() - t1).count());
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> a(argv + 1, argv + argc);
  if (a.size() == 3 && a[0] == "flood") return Flood(a[1], std::atoi(a[2].c_str()));
  if ((a.size() == 6 || a.size() == 7) && a[0] == "hog") {
    return Hog(a[1], std::atoi(a[2].c_str()), std::atoi(a[3].c_str()), std::atoi(a[4].c_str()),
               std::atoi(a[5].c_str()), a.size() == 7 ? std::atof(a[6].c_str()) : 6.0);
  }
  std::fprintf(
      stderr,
      "usage: cdkf_hostile_peer flood PARTITION N\n"
      "       cdkf_hostile_peer hog PARTITION FRAMES DETECTIONS GT_BOXES BATCH_FRAMES [SPACING]\n");
  return 2;
}
