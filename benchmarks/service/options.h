// cdkf_service_bench's options (main.cpp binds them to flags) and its way out on an error.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <string>

namespace cdkf::bench {

struct Options {
  std::string data = CDKF_SAMPLE_DIR;
  std::string preset = "cdkf";
  int batch = 8;         // [frames] per batch, as cdkf submit --batch
  int window = 4;        // [batches] in flight, as cdkf submit --window
  int repeat = 5;        // runs of the data set per client, configuration and cycle
  int cycles = 3;        // cycles of every measurement (server RSS read after each)
  int clients = 8;       // concurrent clients of the multi-client configurations
  int workers = 2;       // cdkf-server --workers
  uint32_t domain = 42;  // DDS domain of the benchmark (kept apart from tests on domain 0)
  std::string server = std::string(CDKF_BIN_DIR) + "/cdkf-server";
  std::string baseline_server;  // a second cdkf-server measured back to back with `server`
  std::string server_store;     // `server` on this PostgreSQL database (--store); "" = SQLite
  std::string json_path;
  std::string dds_config;
  bool echo = false;  // internal: run as the echo peer
  std::string partition;
  bool keep = false;
  bool dds_only = false;  // only the DDS echo configurations (transport experiments)
  int scaling = 0;        // > 0: only the shared-servers comparison with 1..scaling servers
};

[[noreturn]] inline void Die(const std::string& what) {
  std::cerr << "cdkf_service_bench: " << what << "\n";
  std::exit(1);
}

}  // namespace cdkf::bench
