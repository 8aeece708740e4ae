#include "cdkf/storage/checkpointer.h"

#include <algorithm>
#include <utility>

namespace cdkf::storage {

Result<std::unique_ptr<BackgroundCheckpointer>> BackgroundCheckpointer::Start(
    const std::string& path, std::chrono::milliseconds interval,
    std::function<void(const Status&)> on_error, int restart_pages) {
  if (interval.count() <= 0) {
    return Status::InvalidArgument("checkpoint interval must be positive, got " +
                                   std::to_string(interval.count()) + " ms");
  }
  OpenOptions options;
  options.auto_checkpoint = false;
  Result<RunStore> store = RunStore::Open(path, options);
  if (!store.ok()) return store.status().WithPrefix("checkpointer");
  return std::unique_ptr<BackgroundCheckpointer>(
      new BackgroundCheckpointer(std::move(*store), interval, std::move(on_error), restart_pages));
}

BackgroundCheckpointer::BackgroundCheckpointer(RunStore store, std::chrono::milliseconds interval,
                                               std::function<void(const Status&)> on_error,
                                               int restart_pages)
    : store_(std::move(store)),
      interval_(interval),
      on_error_(std::move(on_error)),
      restart_pages_(restart_pages) {
  thread_ = std::thread([this] { Loop(); });
}

BackgroundCheckpointer::~BackgroundCheckpointer() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

int64_t BackgroundCheckpointer::checkpoints() const {
  std::lock_guard<std::mutex> l(mu_);
  return checkpoints_;
}

int64_t BackgroundCheckpointer::largest_wal_pages() const {
  std::lock_guard<std::mutex> l(mu_);
  return largest_wal_pages_;
}

void BackgroundCheckpointer::Loop() {
  bool reported = false;
  bool restart = false;
  auto once = [&] {
    Result<CheckpointResult> c = store_.Checkpoint(restart);
    restart = c.ok() && c->wal_frames > restart_pages_;
    std::lock_guard<std::mutex> l(mu_);
    if (c.ok()) {
      ++checkpoints_;
      largest_wal_pages_ = std::max<int64_t>(largest_wal_pages_, c->wal_frames);
      reported = false;
    } else if (!reported) {
      reported = true;
      if (on_error_) on_error_(c.status());
    }
  };
  std::unique_lock<std::mutex> l(mu_);
  while (!cv_.wait_for(l, interval_, [&] { return stopping_; })) {
    l.unlock();
    once();
    l.lock();
  }
  l.unlock();
  once();
}

}  // namespace cdkf::storage
