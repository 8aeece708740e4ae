// BackgroundCheckpointer: checkpoints a SQLite database's write-ahead log from its own connection
// on its own thread, for a writer opened with OpenOptions::auto_checkpoint = false.
//
// SQLite's automatic checkpoint runs inside the commit that crosses its threshold (1,000 WAL
// pages) and makes that commit take 10-100 ms. A passive checkpoint from another connection does
// the same copying without holding up the writer: the writer's commits stay at their usual cost.
// A writer that commits back to back never lets a passive checkpoint finish the whole log, so
// the WAL would never restart; once it holds more than `restart_pages`, passive checkpoints catch
// up and a RESTART follows inside the writer's WriterGate (between two of its transactions):
// at a moment the writer is idle if one comes within `restart_max_wait`, else at once. This
// keeps the WAL bounded.
//
// Thread-safe to destroy from any thread; the destructor stops the thread after one last
// checkpoint.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "cdkf/status.h"
#include "cdkf/storage/sqlite_run_store.h"
#include "cdkf/storage/writer_gate.h"

namespace cdkf::storage {

struct CheckpointerOptions {
  // Time between checkpoints; must be positive.
  std::chrono::milliseconds interval{100};
  // A WAL with more pages than this after a checkpoint is restarted by the next one.
  int restart_pages = 4096;
  // The restart holds the writer up for a few milliseconds (two fsyncs), so it waits, with
  // passive checkpoints every `interval`, for a moment when the writer has been idle for
  // `restart_quiet` (with a WriterGate only), at most `restart_max_wait`; then it goes ahead
  // between two transactions.
  std::chrono::milliseconds restart_quiet{2};
  std::chrono::milliseconds restart_max_wait{250};
  // The writer's gate (OpenOptions::writer_gate of its SqliteRunStore). Null: the restart competes
  // for the lock through SQLite's busy handler alone, and a writer of this process that commits
  // back to back keeps it until it stops (writer_gate.h).
  std::shared_ptr<WriterGate> writer_gate;
  // Receives a failed checkpoint's status, once until a checkpoint succeeds again; may be empty.
  std::function<void(const Status&)> on_error;
};

class BackgroundCheckpointer {
 public:
  // Opens its own connection to `path` and starts checkpointing.
  static Result<std::unique_ptr<BackgroundCheckpointer>> Start(const std::string& path,
                                                               CheckpointerOptions options);

  ~BackgroundCheckpointer();
  BackgroundCheckpointer(const BackgroundCheckpointer&) = delete;
  BackgroundCheckpointer& operator=(const BackgroundCheckpointer&) = delete;

  // What the checkpointer did so far (for tests and statistics), read at one moment.
  struct Stats {
    int64_t checkpoints = 0;        // checkpoints that completed
    int64_t restarts = 0;           // of them, restarts of the WAL
    int64_t quiet_restarts = 0;     // of the restarts, those made while the writer was idle
    int64_t largest_wal_pages = 0;  // the most pages the WAL held at one of them
    double longest_restart_ms = 0;  // the longest a restart held the writer's gate (for a
                                    // forced one: with the wait for the write in progress)
  };
  Stats stats() const;

 private:
  BackgroundCheckpointer(SqliteRunStore store, CheckpointerOptions options);
  void Loop();

  // A restart waits for passive checkpoints to leave at most this many pages uncopied (or for
  // four of them), so that little is copied while the writer waits at the gate.
  static constexpr int kCatchUpPages = 64;

  SqliteRunStore store_;
  const CheckpointerOptions options_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  Stats stats_;
  std::thread thread_;
};

}  // namespace cdkf::storage
