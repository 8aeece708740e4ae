// SharedStore: the service's one RunStore (the storage port) behind one lock: a RunStore is
// thread-compatible, the service's threads are many. With(f) calls f(store) under the lock.
// The last lock in the service's order (tracking_service.h): f must not take another.
#pragma once

#include <memory>
#include <utility>

#include "cdkf/mutex.h"
#include "cdkf/storage/run_store.h"

namespace cdkf::server {

class SharedStore {
 public:
  explicit SharedStore(std::unique_ptr<storage::RunStore> store) : store_(std::move(store)) {}

  template <typename F>
  auto With(F&& f) EXCLUDES(mu_) {
    MutexLock l(&mu_);
    return std::forward<F>(f)(*store_);
  }

 private:
  Mutex mu_;
  const std::unique_ptr<storage::RunStore> store_ PT_GUARDED_BY(mu_);
};

}  // namespace cdkf::server
