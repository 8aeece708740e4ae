// cdkf-server: the long-running CDKF-Track tracking service. Receives runs and batches of
// multi-agent frames over Cyclone DDS, tracks them, persists runs, tracks and per-frame metrics
// to SQLite, and answers queries. SIGINT / SIGTERM finish the batches in hand and close the
// database cleanly.
#include <CLI/CLI.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <optional>
#include <set>
#include <thread>
#include <variant>

#include "cdkf/server/dds_frontend.h"
#include "cdkf/server/peer_check.h"
#include "cdkf/server/server_config.h"
#include "cdkf/server/server_host.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/version.h"

namespace {

namespace server = cdkf::server;
namespace storage = cdkf::storage;

void Log(const char* level, const std::string& msg) {
  std::time_t t = std::time(nullptr);
  char ts[32];
  std::strftime(ts, sizeof(ts), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  std::fprintf(stderr, "%s %s cdkf-server: %s\n", ts, level, msg.c_str());
}

// The exit codes: 1 the server could not start or failed, 2 a usage or configuration error.
constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

// Every option from one table (server_config.h), on the command line and in --config. Returns
// the exit code when main should end at once (a usage error, --help, --version).
std::optional<int> ParseConfig(int argc, char** argv, server::ServerConfig* config) {
  CLI::App app{"cdkf-server: the CDKF-Track cooperative 3D MOT service (Cyclone DDS + SQLite)"};
  app.set_version_flag("--version", std::string("cdkf-server ") + cdkf::kBuild);
  const std::vector<server::ServerOption> options = server::ServerOptions(config);
  for (const server::ServerOption& o : options) {
    if (auto* s = std::get_if<std::string*>(&o.field)) {
      app.add_option(o.flag, **s, o.help);
    } else if (auto* b = std::get_if<bool*>(&o.field)) {
      app.add_flag(o.flag, **b, o.help);
    } else {
      app.add_option(o.flag, *std::get<int64_t*>(o.field), o.help)->check(CLI::Range(o.min, o.max));
    }
  }
  std::string config_file;
  app.add_option("--config", config_file,
                 "JSON server configuration: any of the options above by name (" +
                     server::ServerOptionKeys(options) + "); command-line options override it")
      ->check(CLI::ExistingFile);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (!config_file.empty()) {
    std::set<std::string> given;
    for (const server::ServerOption& o : options)
      if (app.count(o.flag) > 0) given.insert(o.flag);
    if (cdkf::Status st = server::ApplyServerConfigFile(config_file, given, config); !st.ok()) {
      Log("ERROR", st.message());
      return kExitUsage;
    }
  }
  if (cdkf::Status st = server::CheckServerConfig(*config); !st.ok()) {
    Log("ERROR", st.message());
    return kExitUsage;
  }
  if (!config->store.empty() && config->store.rfind("postgresql://", 0) != 0 &&
      config->store.rfind("postgres://", 0) != 0) {
    Log("ERROR", "--store: '" + config->store + "' is not a postgresql:// URI");
    return kExitUsage;
  }
  return std::nullopt;
}

server::DdsFrontend::Options FrontendOptions(const server::ServerConfig& config) {
  server::DdsFrontend::Options opt;
  opt.version = cdkf::kBuild;
  opt.dds.config_path = config.dds_config;
  opt.dds.domain = static_cast<uint32_t>(config.domain);
  opt.dds.partition = config.partition;
  opt.workers = static_cast<int>(config.workers);
  opt.client_partitions = config.client_partitions;
  opt.private_runs = config.private_runs;
  opt.shared = config.shared;
  opt.heavy_batch_cost = config.heavy_batch_cost;
  opt.heavy_eval_cost = config.heavy_eval_cost;
  opt.abandon_after = std::chrono::seconds(config.abandon_after_s);
  opt.warn = [](const std::string& m) { Log("WARN", m); };
  // Fault injection for the test of a reply lost to discovery: the first N replies to each
  // client participant are dropped.
  if (const char* drop = std::getenv("CDKF_FAULT_DROP_FIRST_REPLIES"); drop != nullptr && *drop) {
    opt.drop_first_replies_for_testing = std::atoi(drop);
  }
  return opt;
}

// Signals are taken by a dedicated thread (sigwait), so the handler may call Stop(). A shell
// starts background jobs with SIGINT ignored; restore the default so that sigwait sees it.
sigset_t BlockStopSignals() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  return signals;
}

// What this server announces in its DDS participant's user data, put into opt->dds. Another
// server on this partition with another database would split the runs between the two: with
// --discovery-ms it looks for one before this one changes anything (even its own database).
cdkf::Result<cdkf::protocol::ServerAnnouncement> Announce(const server::ServerConfig& config,
                                                          server::DdsFrontend::Options* opt) {
  cdkf::protocol::ServerAnnouncement announcement =
      server::SqliteServerAnnouncement(config.db, opt->dds, opt->client_partitions, opt->version);
  if (!config.store.empty()) announcement.store = server::PostgresStoreName(config.store);
  announcement.shared = config.shared;
  opt->dds.user_data = cdkf::protocol::EncodeAnnouncement(announcement);
  if (config.discovery_ms > 0) {
    CDKF_RETURN_IF_ERROR(server::CheckNoOtherServer(opt->dds, announcement,
                                                    std::chrono::milliseconds(config.discovery_ms),
                                                    [](const std::string& m) { Log("WARN", m); }));
  }
  return announcement;
}

struct OpenedStore {
  std::unique_ptr<storage::RunStore> store;
  std::unique_ptr<storage::BackgroundCheckpointer> checkpointer;  // SQLite's
};

cdkf::Result<OpenedStore> OpenPostgres(const server::ServerConfig& config,
                                       const cdkf::protocol::ServerAnnouncement& announcement) {
  const std::string server_id =
      announcement.host + ":" + std::to_string(announcement.pid) + ":" +
      std::to_string(std::chrono::steady_clock::now().time_since_epoch().count() % 1000000);
  CDKF_ASSIGN_OR_RETURN(std::unique_ptr<storage::RunStore> store,
                        server::OpenPostgresServerStore(config.store, config.shared, server_id,
                                                        std::chrono::seconds(config.lease_s)));
  return OpenedStore{std::move(store), nullptr};
}

cdkf::Result<OpenedStore> OpenSqlite(const server::ServerConfig& config) {
  storage::OpenOptions open_options;
  open_options.max_size_bytes = config.max_db_mb * 1024 * 1024;
  storage::CheckpointerOptions checkpoint_options;
  checkpoint_options.interval = std::chrono::milliseconds(config.checkpoint_ms);
  checkpoint_options.on_error = [](const cdkf::Status& s) { Log("WARN", s.message()); };
  // The WAL is checkpointed by a second connection on its own thread (server_host.h), not
  // inside the commit that crosses SQLite's threshold: that commit would take 10-100 ms.
  CDKF_ASSIGN_OR_RETURN(server::ServerStore opened,
                        server::OpenServerStore(config.db, open_options, checkpoint_options));
  // Fault injection for the crash tests (tests/client/server_crash_test.cpp): pause inside
  // every batch's commit transaction so that a SIGKILL can land there.
  if (const char* pause = std::getenv("CDKF_FAULT_COMMIT_PAUSE_MS"); pause != nullptr && *pause) {
    const int ms = std::atoi(pause);
    opened.store.SetBeforeCommitHookForTesting([ms](int64_t run, int64_t batch) {
      Log("FAULT", "pausing " + std::to_string(ms) + " ms inside the commit of batch " +
                       std::to_string(batch) + " of run " + std::to_string(run));
      std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    });
  }
  return OpenedStore{std::make_unique<storage::SqliteRunStore>(std::move(opened.store)),
                     std::move(opened.checkpointer)};
}

void WarnOfInterruptedRuns(storage::RunStore& store) {
  auto interrupted = store.ListRuns("", "", storage::RunStatus::kInterrupted);
  if (!interrupted.ok() || interrupted->empty()) return;
  std::string ids;
  for (const auto& r : *interrupted) ids += (ids.empty() ? "" : ", ") + std::to_string(r.id);
  Log("WARN", std::to_string(interrupted->size()) + " runs were interrupted (" + ids +
                  "); continue one with cdkf submit --resume RUN");
}

// Fault injection for the tests of a long evaluation: pause before every run's evaluation, or
// with CDKF_FAULT_EVAL_PAUSE_MIN_COST only before those of runs costing at least that much
// (RunSession::EvaluationCost: a large run's evaluation made long, a small one's not).
void InstallEvaluationPause(server::TrackingService& service) {
  const char* pause = std::getenv("CDKF_FAULT_EVAL_PAUSE_MS");
  if (pause == nullptr || !*pause) return;
  const int ms = std::atoi(pause);
  const char* min_cost = std::getenv("CDKF_FAULT_EVAL_PAUSE_MIN_COST");
  const int64_t from = min_cost != nullptr ? std::atoll(min_cost) : 0;
  service.SetBeforeEvaluateHookForTesting([ms, from, &service](int64_t run) {
    if (from > 0 && service.EvaluationCost(run) < from) return;
    Log("FAULT", "pausing " + std::to_string(ms) + " ms before the evaluation of run " +
                     std::to_string(run));
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
  });
}

// Serves until SIGINT or SIGTERM, then finishes the batches in hand.
cdkf::Status Serve(server::DdsFrontend& frontend, const server::DdsFrontend::Options& opt,
                   const std::string& store_name, const sigset_t& signals) {
  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    Log("INFO", std::string("received ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
                    ", finishing the batches in hand");
    frontend.Stop();
  });
  Log("INFO", "serving on DDS domain " + std::to_string(opt.dds.domain) + ", partition '" +
                  opt.dds.partition +
                  (opt.client_partitions ? "/*' (a partition per client)" : "'") + ", database " +
                  store_name + ", " + std::to_string(opt.workers) + " workers");
  cdkf::Status st = frontend.Run();
  signal_thread.join();
  return st;
}

void LogCheckpoints(const storage::BackgroundCheckpointer& checkpointer) {
  const storage::BackgroundCheckpointer::Stats c = checkpointer.stats();
  char held[32];
  std::snprintf(held, sizeof held, "%.1f", c.longest_restart_ms);
  Log("INFO", "WAL checkpoints: " + std::to_string(c.checkpoints) + ", " +
                  std::to_string(c.restarts) + " restarts (" + std::to_string(c.quiet_restarts) +
                  " while the writer was idle), largest WAL " +
                  std::to_string(c.largest_wal_pages) + " pages, the writer waited at most " +
                  held + " ms for a restart");
}

}  // namespace

int main(int argc, char** argv) {
  server::ServerConfig config;
  if (std::optional<int> code = ParseConfig(argc, argv, &config)) return *code;
  server::DdsFrontend::Options opt = FrontendOptions(config);
  const sigset_t signals = BlockStopSignals();
  cdkf::Result<cdkf::protocol::ServerAnnouncement> announcement = Announce(config, &opt);
  if (!announcement.ok()) {
    Log("ERROR", announcement.status().message());
    return kExitFailed;
  }
  const bool postgres = !config.store.empty();
  cdkf::Result<OpenedStore> opened =
      postgres ? OpenPostgres(config, *announcement) : OpenSqlite(config);
  if (!opened.ok()) {
    Log("ERROR", opened.status().message());
    return kExitFailed;
  }
  WarnOfInterruptedRuns(*opened->store);
  server::TrackingService service(std::move(opened->store), opt.version, config.Limits());
  InstallEvaluationPause(service);
  auto frontend = server::DdsFrontend::Create(opt, &service);
  if (!frontend.ok()) {
    Log("ERROR", frontend.status().message());
    return kExitFailed;
  }
  const cdkf::Status st =
      Serve(**frontend, opt, postgres ? announcement->store : config.db, signals);
  if (opened->checkpointer) LogCheckpoints(*opened->checkpointer);
  opened->checkpointer.reset();  // a last checkpoint, then its connection closes
  if (!st.ok()) {
    Log("ERROR", st.message());
    return kExitFailed;
  }
  Log("INFO", "stopped; database closed");
  return 0;
}
