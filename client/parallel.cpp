#include "parallel.h"

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

namespace cdkf::client {

int ResolveJobs(int jobs) {
  if (jobs >= 1) return jobs;
  return std::max(1u, std::thread::hardware_concurrency());
}

void ParallelFor(size_t n, int jobs, const std::function<void(size_t)>& work) {
  const size_t threads = std::min(n, static_cast<size_t>(std::max(jobs, 1)));
  if (threads <= 1) {
    for (size_t i = 0; i < n; ++i) work(i);
    return;
  }
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i; (i = next.fetch_add(1)) < n;) work(i);
  };
  std::vector<std::thread> pool;
  for (size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();  // the caller is one of the threads
  for (std::thread& t : pool) t.join();
}

}  // namespace cdkf::client
