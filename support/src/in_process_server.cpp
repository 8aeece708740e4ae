#include "cdkf/support/in_process_server.h"

#include <utility>

namespace cdkf::support {

Result<std::unique_ptr<InProcessServer>> InProcessServer::Start(
    const InProcessServerOptions& options) {
  CDKF_ASSIGN_OR_RETURN(server::ServerStore opened, server::OpenServerStore(options.db_path));
  std::unique_ptr<InProcessServer> s(new InProcessServer());
  s->checkpointer_ = std::move(opened.checkpointer);
  s->service_ = std::make_unique<server::TrackingService>(
      std::make_unique<storage::SqliteRunStore>(std::move(opened.store)), options.version,
      options.limits);
  if (options.serve_dds) {
    server::DdsFrontend::Options dds = options.dds;
    dds.version = options.version;
    CDKF_ASSIGN_OR_RETURN(s->frontend_, server::DdsFrontend::Create(dds, s->service_.get()));
    s->thread_ = std::thread([f = s->frontend_.get()] { (void)f->Run(); });
  }
  return s;
}

InProcessServer::~InProcessServer() {
  if (frontend_) {
    frontend_->Stop();
    thread_.join();
  }
  frontend_.reset();
  service_.reset();
  checkpointer_.reset();
}

}  // namespace cdkf::support
