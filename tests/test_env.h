// Locations of the real data and the conformance fixture for tests that need them.
//
// CDKF_DATA points at a folder laid out like shared/data (v2v4real/train/...), CDKF_REFERENCE at
// shared/reference. Tests that need them call GTEST_SKIP with a message when they are unset or
// missing, so the suite runs on a fresh machine without the licensed data.
#pragma once

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>

namespace cdkf::testing {

// Returns the folder named by environment variable `var` if it exists, else "".
inline std::string EnvFolder(const char* var) {
  const char* v = std::getenv(var);
  if (v == nullptr || *v == '\0') return "";
  std::error_code ec;
  if (!std::filesystem::is_directory(v, ec)) return "";
  return v;
}

inline std::string TestDataDir() { return CDKF_TEST_DATA_DIR; }

// A fresh empty temporary directory, removed by the destructor.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "cdkf-test-XXXXXX").string();
    char* p = ::mkdtemp(tmpl.data());
    path_ = p ? p : "";
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const {
    return (std::filesystem::path(path_) / name).string();
  }

 private:
  std::string path_;
};

// The names of this process's threads (/proc/self/task/*/comm), once `expected` are all among
// them or `timeout` has passed (threads name themselves when they start).
inline std::set<std::string> ThreadNames(const std::set<std::string>& expected,
                                         std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (true) {
    std::set<std::string> names;
    std::error_code ec;
    for (const auto& task : std::filesystem::directory_iterator("/proc/self/task", ec)) {
      std::ifstream in(task.path() / "comm");
      std::string name;
      if (std::getline(in, name)) names.insert(name);
    }
    bool all = true;
    for (const std::string& e : expected) all = all && names.count(e) > 0;
    if (all || std::chrono::steady_clock::now() >= end) return names;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace cdkf::testing
