#include "cdkf/server/server_host.h"

#ifdef CDKF_HAVE_POSTGRES
#include "cdkf/storage/postgres_run_store.h"
#endif

#include <utility>

namespace cdkf::server {

Result<ServerStore> OpenServerStore(const std::string& db_path, storage::OpenOptions open,
                                    storage::CheckpointerOptions checkpoint) {
  open.auto_checkpoint = false;
  open.exclusive = true;  // one server per database file (storage/database_lock.h)
  open.writer_gate = std::make_shared<storage::WriterGate>();
  CDKF_ASSIGN_OR_RETURN(storage::SqliteRunStore store,
                        storage::SqliteRunStore::Open(db_path, open));
  checkpoint.writer_gate = open.writer_gate;
  CDKF_ASSIGN_OR_RETURN(std::unique_ptr<storage::BackgroundCheckpointer> checkpointer,
                        storage::BackgroundCheckpointer::Start(db_path, checkpoint));
  return ServerStore{std::move(store), std::move(checkpointer)};
}

Result<std::unique_ptr<storage::RunStore>> OpenPostgresServerStore(const std::string& uri,
                                                                   bool shared,
                                                                   const std::string& server_id,
                                                                   std::chrono::seconds lease) {
#ifdef CDKF_HAVE_POSTGRES
  storage::PostgresRunStore::Options options;
  options.exclusive = !shared;
  options.shared = shared;
  options.server_id = server_id;
  options.lease = lease;
  CDKF_ASSIGN_OR_RETURN(storage::PostgresRunStore store,
                        storage::PostgresRunStore::Open(uri, options));
  return std::unique_ptr<storage::RunStore>(
      std::make_unique<storage::PostgresRunStore>(std::move(store)));
#else
  (void)uri;
  (void)shared;
  (void)server_id;
  (void)lease;
  return Status::InvalidArgument(
      "--store: this cdkf-server was built without libpq (apt-get install libpq-dev and rebuild)");
#endif
}

std::string PostgresStoreName(const std::string& uri) {
  // postgresql://user:password@host/db -> postgresql://user@host/db
  std::string name = uri;
  const size_t scheme = name.find("://");
  const size_t at = name.find('@', scheme == std::string::npos ? 0 : scheme + 3);
  if (scheme != std::string::npos && at != std::string::npos) {
    const size_t colon = name.find(':', scheme + 3);
    if (colon != std::string::npos && colon < at) name.erase(colon, at - colon);
  }
  return "postgresql:" + name;
}

}  // namespace cdkf::server
