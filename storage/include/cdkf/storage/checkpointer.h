// BackgroundCheckpointer: checkpoints a SQLite database's write-ahead log from its own connection
// on its own thread, for a writer opened with OpenOptions::auto_checkpoint = false.
//
// SQLite's automatic checkpoint runs inside the commit that crosses its threshold (1,000 WAL
// pages) and makes that commit take 10-100 ms. A passive checkpoint from another connection does
// the same copying without holding up the writer: the writer's commits stay at their usual cost
// and the WAL stays bounded (it restarts from its beginning once checkpointed).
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
#include "cdkf/storage/run_store.h"

namespace cdkf::storage {

class BackgroundCheckpointer {
 public:
  // Opens its own connection to `path` and checkpoints passively every `interval`; when the WAL
  // holds more than `restart_pages` pages after that (a writer committing without pause never
  // lets it restart), the next checkpoint restarts it (RunStore::Checkpoint). `on_error` (may
  // be empty) receives a failed checkpoint's status, once until a checkpoint succeeds again.
  static Result<std::unique_ptr<BackgroundCheckpointer>> Start(
      const std::string& path, std::chrono::milliseconds interval,
      std::function<void(const Status&)> on_error = {}, int restart_pages = 4096);

  ~BackgroundCheckpointer();
  BackgroundCheckpointer(const BackgroundCheckpointer&) = delete;
  BackgroundCheckpointer& operator=(const BackgroundCheckpointer&) = delete;

  // Checkpoints that completed so far, and the most pages the WAL held at one of them (for
  // tests and statistics).
  int64_t checkpoints() const;
  int64_t largest_wal_pages() const;

 private:
  BackgroundCheckpointer(RunStore store, std::chrono::milliseconds interval,
                         std::function<void(const Status&)> on_error, int restart_pages);
  void Loop();

  RunStore store_;
  const std::chrono::milliseconds interval_;
  const std::function<void(const Status&)> on_error_;
  const int restart_pages_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stopping_ = false;
  int64_t checkpoints_ = 0;
  int64_t largest_wal_pages_ = 0;
  std::thread thread_;
};

}  // namespace cdkf::storage
