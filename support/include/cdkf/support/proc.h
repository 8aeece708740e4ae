// What /proc and the kernel's clocks say about a process: resident memory, CPU time of a
// process, of this process and of the calling thread; and a sampler of a process's resident
// memory on its own thread. Linux only. The readers are safe to call from any thread.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <string>
#include <thread>

namespace cdkf::support {

// A field of /proc/PID/status in kB (VmRSS, VmHWM); -1 when unreadable.
long ProcStatusKb(pid_t pid, const std::string& field);

// User + system CPU time of a process [s] (/proc/PID/stat utime + stime); -1 when unreadable.
double ProcCpuSeconds(pid_t pid);

// CPU time of this process, all threads [s].
double SelfCpuSeconds();

// CPU time of the calling thread [s].
double ThreadCpuSeconds();

// Samples a process's VmRSS every 10 ms on its own thread, from construction to destruction.
class RssSampler {
 public:
  explicit RssSampler(pid_t pid);
  ~RssSampler();
  RssSampler(const RssSampler&) = delete;
  RssSampler& operator=(const RssSampler&) = delete;

  // The largest VmRSS sampled so far [kB].
  long max_kb() const { return max_kb_; }

 private:
  void Loop();

  pid_t pid_;
  std::atomic<bool> stop_{false};
  std::atomic<long> max_kb_{0};
  std::thread thread_;
};

}  // namespace cdkf::support
