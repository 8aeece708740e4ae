#include "cdkf/storage/checkpointer.h"

#include <pthread.h>

#include <algorithm>
#include <optional>
#include <utility>

namespace cdkf::storage {

Result<std::unique_ptr<BackgroundCheckpointer>> BackgroundCheckpointer::Start(
    const std::string& path, CheckpointerOptions options) {
  if (options.interval.count() <= 0) {
    return Status::InvalidArgument("checkpoint interval must be positive, got " +
                                   std::to_string(options.interval.count()) + " ms");
  }
  if (options.restart_quiet.count() < 0 || options.restart_max_wait.count() < 0) {
    return Status::InvalidArgument(
        "checkpoint restart_quiet / restart_max_wait must not be "
        "negative, got " +
        std::to_string(options.restart_quiet.count()) + " / " +
        std::to_string(options.restart_max_wait.count()) + " ms");
  }
  if (options.restart_pages < 0) {
    return Status::InvalidArgument("checkpoint restart_pages must not be negative, got " +
                                   std::to_string(options.restart_pages));
  }
  OpenOptions open;
  open.auto_checkpoint = false;
  Result<SqliteRunStore> store = SqliteRunStore::Open(path, open);
  if (!store.ok()) return store.status().WithPrefix("checkpointer");
  return std::unique_ptr<BackgroundCheckpointer>(
      new BackgroundCheckpointer(std::move(*store), std::move(options)));
}

BackgroundCheckpointer::BackgroundCheckpointer(SqliteRunStore store, CheckpointerOptions options)
    : store_(std::move(store)), options_(std::move(options)) {
  thread_ = std::thread([this] {
    // Named as top -H, ps -L, gdb and perf show it (at most 15 characters).
    (void)pthread_setname_np(pthread_self(), "cdkf-checkpoint");
    Loop();
  });
}

BackgroundCheckpointer::~BackgroundCheckpointer() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

BackgroundCheckpointer::Stats BackgroundCheckpointer::stats() const {
  std::lock_guard<std::mutex> l(mu_);
  return stats_;
}

void BackgroundCheckpointer::Loop() {
  bool reported = false;
  WriterGate* const gate = options_.writer_gate.get();
  auto stopping = [&] {
    std::lock_guard<std::mutex> l(mu_);
    return stopping_;
  };
  // Passive checkpoints until at most kCatchUpPages are left uncopied (or four of them): each
  // copies what was appended during the one before.
  auto catch_up = [&](Result<CheckpointResult> c) {
    for (int i = 0; i < 4 && c.ok() && c->wal_frames - c->checkpointed_frames > kCatchUpPages;
         ++i) {
      c = store_.Checkpoint(false);
    }
    return c;
  };
  auto once = [&] {
    Result<CheckpointResult> c = store_.Checkpoint(false);
    bool restarted = false, quiet = false;
    if (c.ok() && c->wal_frames > options_.restart_pages) {
      // The writer waits while the gate is held, so first catch up without it, and take the
      // gate when the writer has been idle for a while, if that happens soon enough.
      c = catch_up(std::move(c));
      const auto give_up = std::chrono::steady_clock::now() + options_.restart_max_wait;
      while (c.ok() && gate != nullptr && !stopping()) {
        const auto now = std::chrono::steady_clock::now();
        if (now >= give_up) break;
        if (gate->AcquireWhenQuiet(options_.restart_quiet,
                                   std::min(give_up, now + options_.interval))) {
          quiet = true;
          break;
        }
        c = catch_up(store_.Checkpoint(false));
      }
      if (c.ok()) {
        const auto start = std::chrono::steady_clock::now();
        if (gate != nullptr && !quiet) gate->Acquire();
        Result<CheckpointResult> r = store_.Checkpoint(true);
        if (gate != nullptr) gate->Release();
        const double held =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
        restarted = r.ok() && !r->busy;
        c = std::move(r);  // its wal_frames: the WAL just before the restart
        std::lock_guard<std::mutex> l(mu_);
        stats_.longest_restart_ms = std::max(stats_.longest_restart_ms, held);
      }
    }
    std::lock_guard<std::mutex> l(mu_);
    if (c.ok()) {
      ++stats_.checkpoints;
      if (restarted) ++stats_.restarts;
      if (restarted && quiet) ++stats_.quiet_restarts;
      stats_.largest_wal_pages = std::max<int64_t>(stats_.largest_wal_pages, c->wal_frames);
      reported = false;
    } else if (!reported) {
      reported = true;
      if (options_.on_error) options_.on_error(c.status());
    }
  };
  std::unique_lock<std::mutex> l(mu_);
  while (!cv_.wait_for(l, options_.interval, [&] { return stopping_; })) {
    l.unlock();
    once();
    l.lock();
  }
  l.unlock();
  once();
}

}  // namespace cdkf::storage
