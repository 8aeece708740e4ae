// Child processes for the programs that drive the real binaries (the tests of build/bin/cdkf and
// cdkf-server, cdkf_service_bench's server and echo peer): start with arguments and extra
// environment, stdout/stderr to files, stop with a signal, wait with a timeout, and wait for a
// line in what they logged. A ChildProcess is owned by one thread; it is not copyable.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace cdkf::support {

// The whole file; "" when it cannot be read.
std::string ReadFile(const std::string& path);

// Runs a shell command; returns its exit status (-1 when it did not exit) and fills `output`
// with its stdout.
int Shell(const std::string& cmd, std::string* output);

class ChildProcess {
 public:
  // Starts `program` with `args`; `env` entries ("NAME=value") are added to the environment;
  // stdout goes to `out_file` and stderr to `err_file` (both appended; "" = /dev/null; the same
  // file for both: one open file, so that their lines interleave in order).
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const std::string& out_file, const std::string& err_file,
               const std::vector<std::string>& env = {});
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  // SIGKILL if it still runs.
  ~ChildProcess();

  // Its pid; 0 once it has been waited for.
  pid_t pid() const { return pid_; }

  // Sends `sig` and waits up to 60 s for the exit. Returns the exit code (128 + signal when
  // killed), -1 when it did not exit in time.
  int Signal(int sig);

  // SIGTERM, up to `grace` for the exit, then SIGKILL. Returns the exit code (128 + signal).
  int Stop(std::chrono::milliseconds grace);

  // Waits up to `timeout` for the exit; returns its code (128 + signal), or -1 on timeout.
  int Wait(std::chrono::milliseconds timeout);

  bool running();

  // Waits until the stderr file contains `text`; false after `timeout`, or as soon as the
  // process has exited without logging it.
  bool WaitForLog(const std::string& text, std::chrono::milliseconds timeout);

 private:
  pid_t pid_ = 0;
  int status_ = -1;
  std::string err_file_;
};

}  // namespace cdkf::support
