// The README's shell examples, for the tests that run them as written (README examples must run
// on a fresh machine): the file, a ```sh block under a heading, and the substitutions a test
// makes (this build's binaries, the shared data's folder).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

namespace cdkf::testing {

inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The repository's README.md (CDKF_SAMPLE_DIR is <repository>/data/sample).
inline std::string Readme() { return ReadAll(std::string(CDKF_SAMPLE_DIR) + "/../../README.md"); }

// The first ```sh block after `heading` in `text`; "" when there is none.
inline std::string ShellBlockAfter(const std::string& text, const std::string& heading) {
  const size_t h = text.find(heading);
  if (h == std::string::npos) return "";
  const size_t open = text.find("```sh\n", h);
  if (open == std::string::npos) return "";
  const size_t close = text.find("```", open + 6);
  return close == std::string::npos ? "" : text.substr(open + 6, close - open - 6);
}

inline void ReplaceAll(std::string* s, const std::string& from, const std::string& to) {
  for (size_t p = s->find(from); p != std::string::npos; p = s->find(from, p + to.size())) {
    s->replace(p, from.size(), to);
  }
}

}  // namespace cdkf::testing
