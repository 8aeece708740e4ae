#include "source_commit.h"

#include <array>
#include <cctype>
#include <cstdio>
#include <cstdlib>

namespace cdkf::client {

namespace {

// The standard output of `command` (its standard error discarded), or "" when it fails.
std::string Output(const char* command) {
  FILE* p = popen(command, "r");
  if (p == nullptr) return "";
  std::string out;
  std::array<char, 256> buf{};
  size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  return pclose(p) == 0 ? out : "";
}

}  // namespace

std::string SourceCommit() {
  if (const char* env = std::getenv("CDKF_SOURCE_COMMIT"); env != nullptr) return env;
  std::string commit = Output("git rev-parse --verify -q HEAD 2>/dev/null");
  while (!commit.empty() && std::isspace(static_cast<unsigned char>(commit.back())))
    commit.pop_back();
  if (commit.size() != 40) return "";
  for (const char c : commit)
    if (!std::isxdigit(static_cast<unsigned char>(c))) return "";
  if (!Output("git status --porcelain --untracked-files=no 2>/dev/null").empty()) {
    commit += "+dirty";
  }
  return commit;
}

}  // namespace cdkf::client
