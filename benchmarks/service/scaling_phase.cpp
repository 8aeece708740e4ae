// cdkf_service_bench --scaling N --server-store URI: several cdkf-servers sharing one PostgreSQL
// database (cdkf-server --shared) against one server on SQLite, and what each part costs.
//
//   commit alone  W = 1..N threads, each with its own connection (a store opened as a shared
//                 server opens it), commit the rows and input blobs of the payload's batches
//                 (RunStore::CommitBatch): the database's commit rate with W writers
//   service       --clients clients (threads, one Session each) submit --repeat runs each to
//                 1 server on SQLite, then to 1, 2, ... N shared servers on PostgreSQL; the
//                 clients address their BeginRun to a server at random (client/rpc.h)
//
// CPU per frame is counted for each part: the servers (all of them), the PostgreSQL processes
// of this machine (every process named "postgres": the backends of the servers' connections,
// the WAL writer, the checkpointer) and the clients (this process). On one machine the parts
// share its cores, so the table ends with a projection: the frames/s one server machine can
// track (its cores over the servers' CPU per frame, and its one committer's round trip) against
// what the database machine can commit (its cores over PostgreSQL's CPU per frame, and the
// commit rate measured alone), and which binds first as server machines are added.
#include <dirent.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cdkf/server/server_host.h"
#include "cdkf/support/proc.h"
#include "cdkf/support/process.h"
#include "phases.h"

namespace cdkf::bench {
namespace {

using support::ChildProcess;
using support::ProcCpuSeconds;
using support::ReadFile;

// CPU seconds of every process of this machine named "postgres" (0 when there are none: a
// database on another host).
double PostgresCpuSeconds() {
  double total = 0;
  DIR* proc = ::opendir("/proc");
  if (proc == nullptr) return 0;
  while (const dirent* e = ::readdir(proc)) {
    const pid_t pid = static_cast<pid_t>(std::atoi(e->d_name));
    if (pid <= 0) continue;
    std::ifstream comm("/proc/" + std::string(e->d_name) + "/comm");
    std::string name;
    if (std::getline(comm, name) && name == "postgres") total += ProcCpuSeconds(pid);
  }
  ::closedir(proc);
  return total;
}

struct CommitAlone {
  int writers = 0;
  int64_t frames = 0;
  double wall_s = 0, fps = 0, pg_cpu_ms = 0, client_cpu_ms = 0;
  Stats commit;
};

CommitAlone MeasureCommitAlone(const Bench& b, int writers) {
  CommitAlone r;
  r.writers = writers;
  std::vector<std::unique_ptr<storage::RunStore>> stores;
  for (int w = 0; w < writers; ++w) {
    auto s = server::OpenPostgresServerStore(b.o.server_store, true,
                                             "bench-commit-" + std::to_string(w));
    if (!s.ok()) Die("commit alone: " + s.status().ToString());
    stores.push_back(std::move(*s));
  }
  std::vector<std::vector<double>> ms(writers);
  const double pg0 = PostgresCpuSeconds(), self0 = support::SelfCpuSeconds();
  const auto t0 = Clock::now();
  std::vector<std::thread> threads;
  for (int w = 0; w < writers; ++w) {
    threads.emplace_back([&, w] {
      storage::RunStore& store = *stores[w];
      for (int run = 0; run < b.o.repeat; ++run) {
        storage::RunInfo info;
        info.name = "commit-alone";
        info.preset = "bench";
        info.config_json = "{}";
        Result<int64_t> id = store.BeginRun(info);
        if (!id.ok()) Die(id.status().ToString());
        for (size_t i = 0; i < b.rows.size(); ++i) {
          const auto t = Clock::now();
          auto done =
              store.CommitBatch(*id, static_cast<int64_t>(i), b.rows[i], &b.payload.encoded[i]);
          if (!done.ok()) Die(done.status().ToString());
          ms[w].push_back(Ms(Clock::now() - t));
        }
        if (Status s = store.FinishRun(*id, storage::RunStatus::kComplete, "{}"); !s.ok()) {
          Die(s.ToString());
        }
      }
    });
  }
  for (std::thread& t : threads) t.join();
  r.wall_s = Secs(Clock::now() - t0);
  r.frames = static_cast<int64_t>(writers) * b.o.repeat * b.payload.frames;
  r.fps = static_cast<double>(r.frames) / r.wall_s;
  r.pg_cpu_ms = PerFrameMs(PostgresCpuSeconds() - pg0, r.frames);
  r.client_cpu_ms = PerFrameMs(support::SelfCpuSeconds() - self0, r.frames);
  std::vector<double> all;
  for (const auto& v : ms) all.insert(all.end(), v.begin(), v.end());
  r.commit = Summarize(all);
  return r;
}

struct ServiceRun {
  std::string label;
  int servers = 0;
  PhaseResult phase;
  double server_cpu_ms = 0, pg_cpu_ms = 0, client_cpu_ms = 0;
};

ServiceRun MeasureService(const Bench& b, const std::string& label, const std::string& store,
                          int servers, int index) {
  ServiceRun r;
  r.label = label;
  r.servers = servers;
  transport::DdsConfig dds;
  dds.config_path = b.o.dds_config;
  dds.domain = b.o.domain;
  dds.partition = "cdkf-bench-scaling-" + std::to_string(::getpid()) + "-" + std::to_string(index);
  std::vector<std::unique_ptr<ChildProcess>> children;
  for (int s = 0; s < servers; ++s) {
    const std::string name = "scaling-" + std::to_string(index) + "-" + std::to_string(s);
    const std::string log = (b.tmp / (name + ".log")).string();
    std::vector<std::string> args = {"--db",        (b.tmp / (name + ".sqlite")).string(),
                                     "--domain",    std::to_string(b.o.domain),
                                     "--partition", dds.partition,
                                     "--workers",   std::to_string(b.o.workers)};
    if (!store.empty()) args.insert(args.end(), {"--store", store, "--shared"});
    if (!b.o.dds_config.empty()) args.insert(args.end(), {"--dds-config", b.o.dds_config});
    children.push_back(std::make_unique<ChildProcess>(b.o.server, args, log, log));
    if (!children.back()->WaitForLog("serving on", std::chrono::seconds(30))) {
      Die(label + ": a server did not start: " + ReadFile(log));
    }
  }
  // Every client sees every server before the first BeginRun (the pick is among those seen).
  std::this_thread::sleep_for(std::chrono::seconds(2));
  auto servers_cpu = [&] {
    double total = 0;
    for (const auto& c : children) total += ProcCpuSeconds(c->pid());
    return total;
  };
  const double server0 = servers_cpu(), pg0 = PostgresCpuSeconds();
  r.phase = RunClients(label, dds, b.payload, b.o.clients, b.o.window, b.o.repeat, b.o.preset,
                       children.front()->pid());
  r.server_cpu_ms = PerFrameMs(servers_cpu() - server0, r.phase.frames);
  r.pg_cpu_ms = PerFrameMs(PostgresCpuSeconds() - pg0, r.phase.frames);
  r.client_cpu_ms = PerFrameMs(r.phase.client_cpu_s, r.phase.frames);
  for (auto& c : children) {
    if (const int code = c->Stop(std::chrono::seconds(20)); code != 0) {
      Die(label + ": a server exited with " + std::to_string(code));
    }
  }
  return r;
}

json ToJson(const CommitAlone& c) {
  return {{"writers", c.writers},
          {"frames", c.frames},
          {"wall_s", c.wall_s},
          {"frames_per_s", c.fps},
          {"pg_cpu_ms_per_frame", c.pg_cpu_ms},
          {"client_cpu_ms_per_frame", c.client_cpu_ms},
          {"commit_ms", ToJson(c.commit)}};
}

}  // namespace

int RunScaling(Bench& b, int max_servers, const json& machine) {
  if (b.o.server_store.empty()) Die("--scaling needs --server-store postgresql://...");
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  std::printf(
      "Scaling: 1 server on SQLite against 1..%d servers sharing %s (--shared); %d "
      "clients, window %d, %d runs each; this machine has %d cores for every part\n\n",
      max_servers, server::PostgresStoreName(b.o.server_store).c_str(), b.o.clients, b.o.window,
      b.o.repeat, cores);
  WarmUpInProcess(b);  // the rows the commit-alone writers commit

  std::printf(
      "Commit alone (RunStore::CommitBatch of the payload's batches, one connection per "
      "writer):\n  writers  frames/s  commit p50 ms  p99 ms  PostgreSQL CPU ms/frame  "
      "writer CPU ms/frame\n");
  std::vector<CommitAlone> alone;
  for (int w = 1; w <= max_servers; ++w) {
    alone.push_back(MeasureCommitAlone(b, w));
    const CommitAlone& c = alone.back();
    std::printf("  %7d  %8.0f  %13.2f  %6.2f  %23.3f  %19.3f\n", w, c.fps, c.commit.p50,
                c.commit.p99, c.pg_cpu_ms, c.client_cpu_ms);
    std::fflush(stdout);
  }

  std::printf(
      "\nService (%d clients, window %d):\n  configuration           frames/s  batch "
      "p50 ms  p99 ms  CPU ms/frame: servers  PostgreSQL  clients\n",
      b.o.clients, b.o.window);
  std::vector<ServiceRun> runs;
  runs.push_back(MeasureService(b, "SQLite, 1 server", "", 1, 0));
  for (int n = 1; n <= max_servers; ++n) {
    runs.push_back(
        MeasureService(b, "PostgreSQL, " + std::to_string(n) + " server" + (n > 1 ? "s" : ""),
                       b.o.server_store, n, n));
  }
  for (const ServiceRun& r : runs) {
    std::printf("  %-22s  %8.0f  %12.2f  %6.2f  %20.3f  %10.3f  %7.3f\n", r.label.c_str(),
                r.phase.fps, r.phase.latency.p50, r.phase.latency.p99, r.server_cpu_ms, r.pg_cpu_ms,
                r.client_cpu_ms);
  }

  // Projection from the PostgreSQL runs' CPU per frame (their median over 1..N servers).
  std::vector<double> server_ms, pg_ms;
  for (size_t i = 1; i < runs.size(); ++i) {
    server_ms.push_back(runs[i].server_cpu_ms);
    pg_ms.push_back(runs[i].pg_cpu_ms);
  }
  const double s = Median(server_ms), p = Median(pg_ms);
  // A server commits its batches one at a time (its committer thread, server/README.md): one
  // writer's commit round trip bounds it as much as its cores do.
  const double server_by_cpu = cores * 1000.0 / s;
  const double server_by_commit = 1000.0 * b.o.batch / alone.front().commit.p50;
  const double per_server_machine = std::min(server_by_cpu, server_by_commit);
  const double db_by_cpu = cores * 1000.0 / p;
  double db_alone = 0;
  for (const CommitAlone& c : alone) db_alone = std::max(db_alone, c.fps);
  // The database's capacity lies between the rate measured committing alone (a lower bound: the
  // writers ran on its cores) and its CPU bound (an upper one: no I/O or lock waits).
  auto machines = [&](double db) { return db / per_server_machine; };
  auto fixed = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return std::string(buf);
  };
  const std::string verdict =
      machines(db_alone) < 1 ? "the database binds first, already with one server machine"
                             : std::string("one server machine is bound by its ") +
                                   (server_by_commit < server_by_cpu ? "serial commits" : "CPU") +
                                   "; the database binds from " + fixed(machines(db_alone)) + ".." +
                                   fixed(machines(db_by_cpu)) + " server machines on";
  std::printf(
      "\nProjection, per machine of %d cores like this one (clients elsewhere):\n"
      "  a server machine tracks    %8.0f frames/s by its CPU (%d cores / %.3f ms of server CPU "
      "per frame)\n"
      "                             %8.0f frames/s by its serial commits (%d frames a batch / "
      "%.2f ms, one writer's commit p50)\n"
      "  the database machine takes %8.0f frames/s measured committing alone here (best of "
      "1..%d writers; the writers used the same cores)\n"
      "                             %8.0f frames/s at most by its CPU (%d cores / %.3f ms of "
      "PostgreSQL CPU per frame)\n"
      "  => n server machines give min(n x %.0f, %.0f..%.0f) frames/s: %s\n",
      cores, server_by_cpu, cores, s, server_by_commit, b.o.batch, alone.front().commit.p50,
      db_alone, max_servers, db_by_cpu, cores, p, per_server_machine, db_alone, db_by_cpu,
      verdict.c_str());

  if (!b.o.json_path.empty()) {
    json j;
    j["machine"] = machine;
    j["options"] = {{"clients", b.o.clients},
                    {"window", b.o.window},
                    {"repeat", b.o.repeat},
                    {"batch", b.o.batch},
                    {"preset", b.o.preset},
                    {"workers", b.o.workers},
                    {"store", server::PostgresStoreName(b.o.server_store)}};
    j["commit_alone"] = json::array();
    for (const CommitAlone& c : alone) j["commit_alone"].push_back(ToJson(c));
    j["service"] = json::array();
    for (const ServiceRun& r : runs) {
      json one = ToJson(r.phase);
      one["servers"] = r.servers;
      one["server_cpu_ms_per_frame"] = r.server_cpu_ms;
      one["pg_cpu_ms_per_frame"] = r.pg_cpu_ms;
      one["client_cpu_ms_per_frame"] = r.client_cpu_ms;
      j["service"].push_back(one);
    }
    j["projection"] = {{"cores_per_machine", cores},
                       {"server_machine_frames_per_s_by_cpu", server_by_cpu},
                       {"server_machine_frames_per_s_by_commits", server_by_commit},
                       {"database_frames_per_s_by_cpu", db_by_cpu},
                       {"database_frames_per_s_commit_alone", db_alone},
                       {"server_machines_per_database", {machines(db_alone), machines(db_by_cpu)}}};
    std::ofstream(b.o.json_path) << j.dump(2) << "\n";
  }
  return 0;
}

}  // namespace cdkf::bench
