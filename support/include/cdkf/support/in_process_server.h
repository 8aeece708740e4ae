// The tracking service wired in process the way cdkf-server wires it: the store opened by
// server::OpenServerStore (no automatic WAL checkpoint, a background checkpointer sharing the
// writer's gate), a TrackingService over it and, when asked, a DdsFrontend serving on its own
// thread. For the tests and benchmarks that want the server's configuration without its process.
// Not copyable; service() may be called from any thread the TrackingService allows (see its
// header).
#pragma once

#include <memory>
#include <string>
#include <thread>

#include "cdkf/server/dds_frontend.h"
#include "cdkf/server/server_host.h"
#include "cdkf/server/tracking_service.h"
#include "cdkf/status.h"

namespace cdkf::support {

struct InProcessServerOptions {
  std::string db_path;               // the SQLite file (created when absent)
  std::string version = "test";      // the software version the service records and reports
  server::ServiceLimits limits;      // as cdkf-server's options set them
  bool serve_dds = false;            // also a DdsFrontend, serving on a thread until destruction
  server::DdsFrontend::Options dds;  // its options (with serve_dds; its version is `version`)
};

class InProcessServer {
 public:
  static Result<std::unique_ptr<InProcessServer>> Start(const InProcessServerOptions& options);
  // Stops the front end (it finishes the batches in hand), closes the store, then the
  // checkpointer makes its last checkpoint.
  ~InProcessServer();
  InProcessServer(const InProcessServer&) = delete;
  InProcessServer& operator=(const InProcessServer&) = delete;

  server::TrackingService& service() { return *service_; }

 private:
  InProcessServer() = default;

  std::unique_ptr<storage::BackgroundCheckpointer> checkpointer_;
  std::unique_ptr<server::TrackingService> service_;
  std::unique_ptr<server::DdsFrontend> frontend_;  // null without serve_dds
  std::thread thread_;                             // runs frontend_
};

}  // namespace cdkf::support
