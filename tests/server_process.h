// The programs built into build/bin for the tests that drive them: their paths, `cdkf ARGS` run
// to completion, and the real cdkf-server as a child process (child processes themselves are
// cdkf/support/process.h).
#pragma once

#include <csignal>
#include <string>
#include <vector>

#include "cdkf/support/process.h"

namespace cdkf::testing {

// The path of a program built into build/bin.
inline std::string BinPath(const std::string& name) {
  return std::string(CDKF_BIN_DIR) + "/" + name;
}

// Runs `build/bin/cdkf ARGS`; returns its exit status and fills `output` with stdout and stderr.
inline int RunBinary(const std::string& args, std::string* output) {
  return support::Shell(BinPath("cdkf") + " " + args + " 2>&1", output);
}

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
  support::ChildProcess child_;
};

}  // namespace cdkf::testing
