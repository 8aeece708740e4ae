// Child processes for the tests that drive the real binaries (build/bin/cdkf-server, cdkf):
// start with arguments and extra environment, stdout/stderr to files, stop with a signal, wait
// with a timeout, and read what they logged.
#pragma once

#include <array>
#include <chrono>
#include <cstdio>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

namespace cdkf::testing {

// The path of a program built into build/bin.
inline std::string BinPath(const std::string& name) { return std::string(CDKF_BIN_DIR) + "/" + name; }

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs a shell command; returns its exit status and fills `output` with its stdout.
inline int Shell(const std::string& cmd, std::string* output) {
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  std::array<char, 4096> buf{};
  output->clear();
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) output->append(buf.data(), n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Runs `build/bin/cdkf ARGS`; returns its exit status and fills `output` with stdout and stderr.
inline int RunBinary(const std::string& args, std::string* output) {
  return Shell(BinPath("cdkf") + " " + args + " 2>&1", output);
}

class ChildProcess {
 public:
  // Starts `program` with `args`; `env` entries ("NAME=value") are added to the environment;
  // stdout goes to `out_file` and stderr to `err_file` (both appended; "" = /dev/null).
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const std::string& out_file, const std::string& err_file,
               const std::vector<std::string>& env = {})
      : err_file_(err_file) {
    pid_ = ::fork();
    if (pid_ == 0) {
      for (const std::string& e : env) ::putenv(const_cast<char*>(e.c_str()));
      auto redirect = [](const std::string& file, int fd) {
        const int f = ::open(file.empty() ? "/dev/null" : file.c_str(),
                             O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (f >= 0) ::dup2(f, fd);
      };
      redirect(out_file, 1);
      redirect(err_file, 2);
      std::vector<char*> argv;
      argv.push_back(const_cast<char*>(program.c_str()));
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(program.c_str(), argv.data());
      ::_exit(127);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }

  pid_t pid() const { return pid_; }

  // Sends `sig` and waits for the exit. Returns the exit code, or 128 + signal when killed.
  int Signal(int sig) {
    if (pid_ <= 0) return status_;
    ::kill(pid_, sig);
    return Wait(std::chrono::seconds(60));
  }

  // Waits up to `timeout` for the exit; returns its code (128 + signal), or -1 on timeout.
  int Wait(std::chrono::milliseconds timeout) {
    if (pid_ <= 0) return status_;
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      int st = 0;
      const pid_t r = ::waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        pid_ = 0;
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return status_;
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  bool running() {
    if (pid_ <= 0) return false;
    return Wait(std::chrono::milliseconds(0)) == -1;
  }

  // Waits until the stderr file contains `text`; false after `timeout`.
  bool WaitForLog(const std::string& text, std::chrono::milliseconds timeout) const {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (ReadFile(err_file_).find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  }

 private:
  pid_t pid_ = 0;
  int status_ = -1;
  std::string err_file_;
};

// The real cdkf-server on `db` in DDS partition `partition` (plus `extra` options); its stderr
// goes to `log` ("" = /dev/null). Stop() (or the destructor) ends it with SIGTERM.
class ServerProcess {
 public:
  ServerProcess(const std::string& db, const std::string& partition,
                const std::vector<std::string>& extra = {}, const std::string& log = "")
      : child_(BinPath("cdkf-server"), Args(db, partition, extra), "", log) {}
  // SIGTERM; returns the exit code (0 after a clean shutdown).
  int Stop() { return child_.Signal(SIGTERM); }
  ~ServerProcess() { Stop(); }
  pid_t pid() const { return child_.pid(); }

 private:
  static std::vector<std::string> Args(const std::string& db, const std::string& partition,
                                       const std::vector<std::string>& extra) {
    std::vector<std::string> a = {"--db", db, "--partition", partition};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  ChildProcess child_;
};

}  // namespace cdkf::testing
