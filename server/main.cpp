// cdkf-server: the long-running CDKF-Track tracking service. Receives runs and batches of
// multi-agent frames over Cyclone DDS, tracks them, persists runs, tracks and per-frame metrics
// to SQLite, and answers queries. SIGINT / SIGTERM finish the batches in hand and close the
// database cleanly.
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "cdkf/server/dds_frontend.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/storage/checkpointer.h"
#include "cdkf/storage/run_store.h"
#include "cdkf/version.h"

namespace {
void Log(const char* level, const std::string& msg) {
  std::time_t t = std::time(nullptr);
  char ts[32];
  std::strftime(ts, sizeof(ts), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  std::fprintf(stderr, "%s %s cdkf-server: %s\n", ts, level, msg.c_str());
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cdkf-server: the CDKF-Track cooperative 3D MOT service (Cyclone DDS + SQLite)"};
  std::string db = "cdkf.sqlite";
  cdkf::server::DdsFrontend::Options opt;
  opt.version = cdkf::kVersion;
  app.set_version_flag("--version", std::string("cdkf-server ") + cdkf::kVersion);
  app.add_option("--db", db, "SQLite database file (created if missing)");
  app.add_option("--dds-config", opt.dds.config_path,
                 "Cyclone DDS XML configuration (default: $CYCLONEDDS_URI, else the loopback file)");
  app.add_option("--domain", opt.dds.domain, "DDS domain id");
  app.add_option("--partition", opt.dds.partition, "DDS partition");
  app.add_option("--workers", opt.workers, "Runs processed in parallel")->check(CLI::Range(1, 64));
  int abandon_after_s = 600;
  app.add_option("--abandon-after", abandon_after_s,
                 "Seconds without a batch after which a run is failed as abandoned")
      ->check(CLI::Range(1, 86400 * 7));
  cdkf::server::ServiceLimits limits;
  app.add_option("--max-agents", limits.max_agents_per_frame, "Agents per frame")->check(CLI::Range(1, 1000));
  app.add_option("--max-boxes", limits.max_boxes_per_frame, "Detections per frame")->check(CLI::Range(1, 1000000));
  app.add_option("--max-batch-frames", limits.max_frames_per_batch, "Frames per batch")->check(CLI::Range(1, 1000000));
  app.add_option("--max-runs", limits.max_runs_in_flight, "Runs in progress")->check(CLI::Range(1, 100000));
  int checkpoint_ms = 100;
  app.add_option("--checkpoint-ms", checkpoint_ms,
                 "Milliseconds between the background WAL checkpoints")
      ->check(CLI::Range(1, 60000));
  int64_t max_db_mb = 0;
  app.add_option("--max-db-mb", max_db_mb,
                 "Largest size of the database in MiB (0: no limit); a commit past it fails "
                 "its run like a full disk")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 30));
  std::string config_file;
  app.add_option("--config", config_file,
                 "JSON server configuration {db, workers, domain, partition, dds_config}; "
                 "command-line options override it")
      ->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);
  if (!config_file.empty()) {
    std::ifstream in(config_file);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(in);
      if (!j.is_object()) throw std::runtime_error("must be a JSON object");
      for (auto it = j.begin(); it != j.end(); ++it) {
        const std::string& k = it.key();
        if (k != "db" && k != "workers" && k != "domain" && k != "partition" && k != "dds_config") {
          throw std::runtime_error("unknown key '" + k + "' (db, workers, domain, partition, dds_config)");
        }
        if (app.count("--" + (k == "dds_config" ? std::string("dds-config") : k)) > 0) continue;
        if (k == "db") db = it->get<std::string>();
        else if (k == "workers") opt.workers = it->get<int>();
        else if (k == "domain") opt.dds.domain = it->get<uint32_t>();
        else if (k == "partition") opt.dds.partition = it->get<std::string>();
        else if (k == "dds_config") opt.dds.config_path = it->get<std::string>();
        else throw std::runtime_error("unknown key '" + k + "'");
      }
      if (opt.workers < 1 || opt.workers > 64) throw std::runtime_error("workers must be in 1..64");
    } catch (const std::exception& e) {
      Log("ERROR", config_file + ": " + e.what());
      return 2;
    }
  }

  // Signals are taken by a dedicated thread (sigwait), so the handler may call Stop(). A shell
  // starts background jobs with SIGINT ignored; restore the default so that sigwait sees it.
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  cdkf::storage::OpenOptions open_options;
  open_options.max_size_bytes = max_db_mb * 1024 * 1024;
  // The WAL is checkpointed by a second connection on its own thread (below), not inside the
  // commit that crosses SQLite's threshold: that commit would take 10-100 ms.
  open_options.auto_checkpoint = false;
  open_options.writer_gate = std::make_shared<cdkf::storage::WriterGate>();
  auto store = cdkf::storage::RunStore::Open(db, open_options);
  if (!store.ok()) {
    Log("ERROR", store.status().message());
    return 1;
  }
  cdkf::storage::CheckpointerOptions checkpoint_options;
  checkpoint_options.interval = std::chrono::milliseconds(checkpoint_ms);
  checkpoint_options.writer_gate = open_options.writer_gate;
  checkpoint_options.on_error = [](const cdkf::Status& s) { Log("WARN", s.message()); };
  auto checkpointer = cdkf::storage::BackgroundCheckpointer::Start(db, checkpoint_options);
  if (!checkpointer.ok()) {
    Log("ERROR", checkpointer.status().message());
    return 1;
  }
  if (auto interrupted = store->ListRuns("", "", cdkf::storage::RunStatus::kInterrupted);
      interrupted.ok() && !interrupted->empty()) {
    std::string ids;
    for (const auto& r : *interrupted) ids += (ids.empty() ? "" : ", ") + std::to_string(r.id);
    Log("WARN", std::to_string(interrupted->size()) + " runs were interrupted (" + ids +
                    "); continue one with cdkf submit --resume RUN");
  }
  // Fault injection for the crash tests (tests/client/server_crash_test.cpp): pause inside every
  // batch's commit transaction so that a SIGKILL can land there.
  if (const char* pause = std::getenv("CDKF_FAULT_COMMIT_PAUSE_MS"); pause != nullptr && *pause) {
    const int ms = std::atoi(pause);
    store->SetBeforeCommitHookForTesting([ms](int64_t run, int64_t batch) {
      Log("FAULT", "pausing " + std::to_string(ms) + " ms inside the commit of batch " +
                       std::to_string(batch) + " of run " + std::to_string(run));
      std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    });
  }
  opt.abandon_after = std::chrono::seconds(abandon_after_s);
  cdkf::server::TrackingService service(std::move(*store), opt.version, limits);
  auto frontend = cdkf::server::DdsFrontend::Create(opt, &service);
  if (!frontend.ok()) {
    Log("ERROR", frontend.status().message());
    return 1;
  }
  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    Log("INFO", std::string("received ") + (sig == SIGINT ? "SIGINT" : "SIGTERM") +
                    ", finishing the batches in hand");
    (*frontend)->Stop();
  });
  Log("INFO", "serving on DDS domain " + std::to_string(opt.dds.domain) + ", partition '" +
                  opt.dds.partition + "', database " + db + ", " + std::to_string(opt.workers) +
                  " workers");
  cdkf::Status st = (*frontend)->Run();
  signal_thread.join();
  {
    const cdkf::storage::BackgroundCheckpointer::Stats c = (*checkpointer)->stats();
    char held[32];
    std::snprintf(held, sizeof held, "%.1f", c.longest_restart_ms);
    Log("INFO", "WAL checkpoints: " + std::to_string(c.checkpoints) + ", " +
                    std::to_string(c.restarts) + " restarts (" + std::to_string(c.quiet_restarts) +
                    " while the writer was idle), largest WAL " +
                    std::to_string(c.largest_wal_pages) + " pages, the writer waited at most " +
                    held + " ms for a restart");
  }
  checkpointer->reset();  // a last checkpoint, then its connection closes
  if (!st.ok()) {
    Log("ERROR", st.message());
    return 1;
  }
  Log("INFO", "stopped; database closed");
  return 0;
}
