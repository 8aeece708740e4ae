#include "cdkf/server/server_host.h"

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

}  // namespace cdkf::server
