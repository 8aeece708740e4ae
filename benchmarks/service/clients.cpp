#include "clients.h"

#include <barrier>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "cdkf/support/proc.h"
#include "options.h"
#include "rpc.h"

namespace cdkf::bench {
namespace {

using support::ProcCpuSeconds;
using support::SelfCpuSeconds;
using transport::FrameBatch;

struct ClientResult {
  std::vector<double> batch_ms;  // send -> ack of every batch
  std::vector<double> begin_ms, end_ms;
  std::vector<std::pair<Clock::time_point, Clock::time_point>> streams;  // first send, last ack
  int64_t frames = 0, batches = 0;
  Clock::time_point first_send{}, last_ack{};
  std::string error;
};

// Submits `runs` runs of the payload as `cdkf submit` does: BeginRun, Stream with `window`,
// EndRun. The session is connected (and one request answered) before `start` is passed.
ClientResult SubmitRuns(const transport::DdsConfig& dds, const Payload& payload, int runs,
                        int window, const std::string& preset, const std::string& name,
                        std::barrier<>* start) {
  ClientResult res;
  const bool debug = std::getenv("CDKF_BENCH_DEBUG") != nullptr;  // print batches over 50 ms
  auto fail = [&](const std::string& e) {
    res.error = e;
    if (start) start->arrive_and_drop();
    return res;
  };
  auto session = client::Session::Create(dds, std::chrono::milliseconds(10000), 2);
  if (!session.ok()) return fail(session.status().ToString());
  if (auto st = (*session)->Ask(protocol::StatusRequest{}); !st.ok()) {
    return fail(st.status().message());
  }
  auto begin_request = [&](const std::string& run_name) {
    protocol::BeginRunRequest begin;
    begin.name = run_name;
    begin.preset = preset;
    begin.dataset = payload.dir;
    begin.protocol = "3d";
    return begin;
  };
  {
    // A one-batch run first: Session waits for the request and reply topics to match, not for
    // the batch topic, so the first batch of a fresh session can wait 100-200 ms for DDS
    // discovery and a retransmission (see benchmarks/SERVICE.md). That is not measured here.
    auto warm = (*session)->Ask(begin_request(name + "-warmup"));
    if (!warm.ok()) return fail("warm-up: " + warm.status().message());
    std::vector<FrameBatch> one = {payload.batches.front()};
    one[0].run_id = warm->run_id;
    if (Status s = (*session)->Stream(std::move(one), 1, [](const protocol::BatchAck&, size_t) {});
        !s.ok()) {
      return fail("warm-up: " + s.message());
    }
    if (auto e = (*session)->Ask(protocol::EndRunRequest{warm->run_id}); !e.ok()) {
      return fail("warm-up: " + e.status().message());
    }
  }
  if (start) start->arrive_and_wait();
  for (int r = 0; r < runs; ++r) {
    const protocol::BeginRunRequest begin = begin_request(name + "-" + std::to_string(r));
    auto t = Clock::now();
    if (res.first_send == Clock::time_point{}) res.first_send = t;
    auto begun = (*session)->Ask(begin);
    if (!begun.ok()) return fail("begin run: " + begun.status().message());
    res.begin_ms.push_back(Ms(Clock::now() - t));
    const int64_t run = begun->run_id;
    std::vector<FrameBatch> batches = payload.batches;
    for (FrameBatch& b : batches) b.run_id = run;
    const size_t n = batches.size();
    std::vector<Clock::time_point> ack_of(n), arrivals;
    arrivals.reserve(n);
    bool in_order = true;
    const Clock::time_point t0 = Clock::now();
    const Status streamed =
        (*session)->Stream(std::move(batches), window, [&](const protocol::BatchAck& a, size_t) {
          const Clock::time_point now = Clock::now();
          if (a.batch < 0 || a.batch >= static_cast<int64_t>(n)) {
            in_order = false;
          } else {
            ack_of[a.batch] = now;
          }
          arrivals.push_back(now);
        });
    if (!streamed.ok())
      return fail("stream run " + std::to_string(run) + ": " + streamed.message());
    if (!in_order) return fail("stream run " + std::to_string(run) + ": unexpected ack body");
    for (size_t j = 0; j < n; ++j) {
      const Clock::time_point sent = j < static_cast<size_t>(window) ? t0 : arrivals[j - window];
      res.batch_ms.push_back(Ms(ack_of[j] - sent));
      if (debug && res.batch_ms.back() > 50) {
        std::fprintf(stderr, "slow batch: %s run %d batch %zu: %.1f ms\n", name.c_str(), r, j,
                     res.batch_ms.back());
      }
    }
    res.last_ack = arrivals.back();
    res.streams.push_back({t0, arrivals.back()});
    res.frames += payload.frames;
    res.batches += static_cast<int64_t>(n);
    t = Clock::now();
    if (auto e = (*session)->Ask(protocol::EndRunRequest{run}); !e.ok()) {
      return fail("end run: " + e.status().message());
    }
    res.end_ms.push_back(Ms(Clock::now() - t));
  }
  return res;
}

// The stage histograms of the server behind `session`; empty for no session, no answer or a
// server without them (an older --server).
StageSnapshots ReadStages(client::Session* session) {
  StageSnapshots out;
  if (session == nullptr) return out;
  Result<protocol::StatusReply> status = session->Ask(protocol::StatusRequest{});
  if (!status.ok()) return out;
  for (const auto& [name, snapshot] : status->stages) out[name] = snapshot;
  return out;
}

StageSnapshots StagesBetween(const StageSnapshots& before, const StageSnapshots& after) {
  StageSnapshots d;
  for (const auto& [name, a] : after) {
    auto b = before.find(name);
    d[name] = b == before.end() ? a : a.Minus(b->second);
  }
  return d;
}

}  // namespace

std::shared_ptr<client::Session> ConnectStatusSession(const transport::DdsConfig& dds) {
  auto session = client::Session::Create(dds, std::chrono::milliseconds(10000), 2);
  if (!session.ok()) Die("status session: " + session.status().ToString());
  return std::move(*session);
}

json ToJson(const PhaseResult& p) {
  const double f = static_cast<double>(p.frames);
  return {{"clients", p.clients},
          {"window", p.window},
          {"runs_per_client", p.runs_per_client},
          {"frames", p.frames},
          {"batches", p.batches},
          {"stream_s", p.stream_s},
          {"wall_s", p.wall_s},
          {"frames_per_s", p.fps},
          {"wall_frames_per_s", p.wall_fps},
          {"batches_per_s", p.batches_per_s},
          {"peer_cpu_s", p.peer_cpu_s},
          {"client_cpu_s", p.client_cpu_s},
          {"peer_cpu_ms_per_frame", 1000 * p.peer_cpu_s / f},
          {"client_cpu_ms_per_frame", 1000 * p.client_cpu_s / f},
          {"batch_latency", ToJson(p.latency)},
          {"begin_run", ToJson(p.begin)},
          {"end_run", ToJson(p.end)},
          {"server_stages", [&] {
             json st = json::object();
             for (const auto& [name, snap] : p.stages) st[name] = snap.ToJson();
             return st;
           }()}};
}

PhaseResult RunClients(const std::string& name, const transport::DdsConfig& dds,
                       const Payload& payload, int clients, int window, int runs,
                       const std::string& preset, pid_t peer, client::Session* stages_session) {
  const StageSnapshots stages0 = ReadStages(stages_session);
  const double peer_cpu0 = ProcCpuSeconds(peer), client_cpu0 = SelfCpuSeconds();
  std::vector<ClientResult> results(clients);
  std::barrier<> start(clients);
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      results[c] =
          SubmitRuns(dds, payload, runs, window, preset, name + "-c" + std::to_string(c), &start);
    });
  }
  for (auto& t : threads) t.join();
  PhaseResult p;
  p.name = name;
  p.clients = clients;
  p.window = window;
  p.runs_per_client = runs;
  p.peer_cpu_s = ProcCpuSeconds(peer) - peer_cpu0;
  p.client_cpu_s = SelfCpuSeconds() - client_cpu0;
  p.stages = StagesBetween(stages0, ReadStages(stages_session));
  std::vector<double> lat, begin, end;
  std::vector<std::pair<Clock::time_point, Clock::time_point>> streams;
  Clock::time_point first = Clock::time_point::max(), last{};
  for (const ClientResult& r : results) {
    if (!r.error.empty()) Die(name + ": " + r.error);
    lat.insert(lat.end(), r.batch_ms.begin(), r.batch_ms.end());
    begin.insert(begin.end(), r.begin_ms.begin(), r.begin_ms.end());
    end.insert(end.end(), r.end_ms.begin(), r.end_ms.end());
    streams.insert(streams.end(), r.streams.begin(), r.streams.end());
    p.frames += r.frames;
    p.batches += r.batches;
    first = std::min(first, r.first_send);
    last = std::max(last, r.last_ack);
  }
  p.wall_s = Secs(last - first);
  p.stream_s = UnionSeconds(streams);
  p.fps = static_cast<double>(p.frames) / p.stream_s;
  p.wall_fps = static_cast<double>(p.frames) / p.wall_s;
  p.batches_per_s = static_cast<double>(p.batches) / p.stream_s;
  p.latency = Summarize(lat);
  p.begin = Summarize(begin);
  p.end = Summarize(end);
  p.latency_ms = std::move(lat);
  p.begin_ms = std::move(begin);
  p.end_ms = std::move(end);
  return p;
}

PhaseResult Merge(const std::vector<PhaseResult>& rounds) {
  PhaseResult all = rounds.at(0);
  all.frames = all.batches = 0;
  all.wall_s = all.stream_s = all.peer_cpu_s = all.client_cpu_s = 0;
  all.runs_per_client = 0;
  all.stages.clear();
  all.latency_ms.clear();
  all.begin_ms.clear();
  all.end_ms.clear();
  for (const PhaseResult& r : rounds) {
    all.frames += r.frames;
    all.batches += r.batches;
    all.wall_s += r.wall_s;
    all.stream_s += r.stream_s;
    all.peer_cpu_s += r.peer_cpu_s;
    all.client_cpu_s += r.client_cpu_s;
    all.runs_per_client += r.runs_per_client;
    for (const auto& [name, snap] : r.stages) {
      auto it = all.stages.find(name);
      all.stages[name] = it == all.stages.end() ? snap : it->second.Plus(snap);
    }
    all.latency_ms.insert(all.latency_ms.end(), r.latency_ms.begin(), r.latency_ms.end());
    all.begin_ms.insert(all.begin_ms.end(), r.begin_ms.begin(), r.begin_ms.end());
    all.end_ms.insert(all.end_ms.end(), r.end_ms.begin(), r.end_ms.end());
  }
  all.fps = static_cast<double>(all.frames) / all.stream_s;
  all.wall_fps = static_cast<double>(all.frames) / all.wall_s;
  all.batches_per_s = static_cast<double>(all.batches) / all.stream_s;
  all.latency = Summarize(all.latency_ms);
  all.begin = Summarize(all.begin_ms);
  all.end = Summarize(all.end_ms);
  return all;
}

void PrintPhase(const char* label, const PhaseResult& p) {
  std::printf("  %-21s %2d %3d %7lld %9.0f %9.0f %8.3f %8.3f %8.3f %8.3f %8.3f\n", label, p.clients,
              p.window, static_cast<long long>(p.frames), p.wall_fps, p.fps, p.latency.p50,
              p.latency.p99, p.latency.max, PerFrameMs(p.peer_cpu_s, p.frames),
              PerFrameMs(p.client_cpu_s, p.frames));
}

}  // namespace cdkf::bench
