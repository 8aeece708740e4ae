#include "echo.h"

#include <pthread.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "cdkf/transport/dds.h"

namespace cdkf::bench {
namespace {

using nlohmann::json;
using transport::FrameBatch;

// How long the echo's reads wait before they look at the stop flag again (as cdkf-server's).
constexpr std::chrono::milliseconds kEchoPoll{200};

}  // namespace

int RunEcho(const Options& o) {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  transport::DdsConfig dds{o.dds_config, o.domain, o.partition};
  auto participant = transport::Participant::Create(dds);
  if (!participant.ok()) Die(participant.status().ToString());
  auto wakeup = transport::Wakeup::Create(*participant);
  if (!wakeup.ok()) Die(wakeup.status().ToString());
  auto requests = transport::Reader<transport::Request>::Create(*participant, &*wakeup);
  auto batches = transport::Reader<FrameBatch>::Create(*participant, &*wakeup);
  auto replies = transport::Writer<transport::Reply>::Create(*participant);
  if (!requests.ok() || !batches.ok() || !replies.ok()) Die("echo: cannot create DDS entities");
  std::mutex write_mu;
  std::atomic<bool> stop{false};
  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    stop = true;
    (void)wakeup->Trigger();
  });
  std::thread request_thread([&] {
    int64_t next_run = 1;
    while (!stop) {
      auto got = requests->Take(16, kEchoPoll);
      if (!got.ok()) continue;
      for (const transport::Request& q : got->samples) {
        transport::Reply r;
        r.client_id = q.client_id;
        r.request_id = q.request_id;
        r.run_id = q.kind == static_cast<int32_t>(transport::RequestKind::kBeginRun) ? next_run++
                                                                                     : q.run_id;
        r.body = "{}";
        std::lock_guard<std::mutex> l(write_mu);
        (void)replies->Write(r);
      }
    }
  });
  std::fprintf(stderr, "echo ready\n");
  std::map<int64_t, int64_t> frames;  // per run
  while (!stop) {
    auto got = batches->Take(4, kEchoPoll);
    if (!got.ok()) continue;
    for (const FrameBatch& b : got->samples) {
      transport::Reply r;
      r.client_id = b.client_id;
      r.request_id = b.request_id;
      r.run_id = b.run_id;
      r.last_frame_committed = frames[b.run_id] += static_cast<int64_t>(b.frames.size());
      r.body = json{{"batch", b.batch}, {"duplicate", false}}.dump();
      std::lock_guard<std::mutex> l(write_mu);
      (void)replies->Write(r);
    }
  }
  request_thread.join();
  signal_thread.join();
  return 0;
}

}  // namespace cdkf::bench
