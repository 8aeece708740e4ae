// The run store as cdkf-server opens it: SQLite's automatic WAL checkpoint off (it would run
// inside the commit that crosses its threshold and make that commit take 10-100 ms), and a
// BackgroundCheckpointer on a second connection of the same file instead, sharing the writer's
// WriterGate so that its WAL restarts get a turn between write transactions. One function for
// cdkf-server and for the programs that wire the service in process (tests, benchmarks), so that
// they measure and test the server's own configuration.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "cdkf/status.h"
#include "cdkf/storage/checkpointer.h"
#include "cdkf/storage/sqlite_run_store.h"

namespace cdkf::server {

// The store and its checkpointer. The checkpointer runs until it is destroyed (or reset), which
// makes a last checkpoint; the store may be moved into a TrackingService.
struct ServerStore {
  storage::SqliteRunStore store;
  std::unique_ptr<storage::BackgroundCheckpointer> checkpointer;
};

// Opens `db_path` with `open` and starts its checkpointer with `checkpoint`; auto_checkpoint and
// the shared writer_gate of both are set here (whatever the arguments say). The error is the
// store's or the checkpointer's, as their Open / Start return it.
Result<ServerStore> OpenServerStore(const std::string& db_path, storage::OpenOptions open = {},
                                    storage::CheckpointerOptions checkpoint = {});

// The PostgreSQL store as a server opens it (exclusive: storage/postgres_run_store.h), at the
// libpq URI `uri`. InvalidArgument when this build has no PostgreSQL store (no libpq).
// With `shared`, several servers share the database: runs are held under leases of `lease`,
// this server's id is `server_id` (storage::PostgresRunStore::Options).
Result<std::unique_ptr<storage::RunStore>> OpenPostgresServerStore(
    const std::string& uri, bool shared = false, const std::string& server_id = "",
    std::chrono::seconds lease = std::chrono::seconds(10));

// The name of a PostgreSQL store in announcements and logs: "postgresql:" and the URI without
// its password.
std::string PostgresStoreName(const std::string& uri);

}  // namespace cdkf::server
