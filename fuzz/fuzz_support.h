// Support for the fuzz targets in fuzz/ (issue 7): a per-process scratch folder for the parsers
// that read files, a byte reader that turns fuzz input into bounded structured values, and the
// check that stops a run when a property is violated.
//
// Every target is one *_fuzz.cpp defining LLVMFuzzerTestOneInput. It links either with libFuzzer
// (CDKF_FUZZ=ON, clang) or with replay_main.cpp, which feeds it the files of fuzz/corpus/<target>
// and fuzz/regressions/<target> (`ctest -L fuzz`, any compiler). A target may see any bytes: bad
// input must come back as a Status; a crash, a sanitizer report, a hang or an exception that
// escapes is a finding. Not thread-safe: libFuzzer calls a target from one thread.
#pragma once

#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>

// Prints `what` (a std::string expression) and aborts: libFuzzer saves the input as a crash,
// and the replay program dies, failing its ctest entry.
#define CDKF_FUZZ_CHECK(cond, what)                                                \
  do {                                                                             \
    if (!(cond)) ::cdkf::fuzz::Fail(__FILE__, __LINE__, #cond, std::string(what)); \
  } while (0)

namespace cdkf::fuzz {

[[noreturn]] inline void Fail(const char* file, int line, const char* cond,
                              const std::string& what) {
  std::fprintf(stderr, "%s:%d: property violated: %s\n  %s\n", file, line, cond, what.c_str());
  std::fflush(stderr);
  std::abort();
}

// A folder cdkf-fuzz-XXXXXX made on first use and removed at normal exit, one per process so that
// parallel fuzzers and replays do not share files. It lies in $TMPDIR if set, else in /dev/shm
// (memory: rewriting a file on a disk file system costs a write-back per input), else in /tmp.
class ScratchDir {
 public:
  static const std::string& Path() {
    static ScratchDir dir;
    return dir.path_;
  }

 private:
  ScratchDir() {
    const char* tmp = std::getenv("TMPDIR");
    std::string base = tmp && *tmp ? tmp : "/tmp";
    if (!(tmp && *tmp) && ::access("/dev/shm", W_OK | X_OK) == 0) base = "/dev/shm";
    std::string pattern = base + "/cdkf-fuzz-XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) {
      std::perror(("cdkf fuzz: mkdtemp " + pattern).c_str());
      std::abort();
    }
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string path_;
};

// Writes `bytes` to `path` (creating its parent folders); aborts if that fails, since a harness
// that cannot write its input tests nothing.
inline void WriteFile(const std::filesystem::path& path, std::string_view bytes) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  CDKF_FUZZ_CHECK(out.good(), "cannot write scratch file " + path.string());
}

// Writes the input to ScratchDir::Path()/name and returns the path.
inline std::string WriteScratchFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = ScratchDir::Path() + "/" + name;
  WriteFile(path, std::string_view(reinterpret_cast<const char*>(data), size));
  return path;
}

// Reads fuzz input front to back. Once the bytes run out every read returns zero (or the low end
// of its range), so any input gives a well-defined, bounded value.
class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  bool empty() const { return pos_ >= size_; }

  uint8_t Byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  bool Bool() { return Byte() & 1; }

  template <typename T>
  T Bits() {
    uint64_t v = 0;
    for (size_t i = 0; i < sizeof(T); ++i) v |= static_cast<uint64_t>(Byte()) << (8 * i);
    T out;
    std::memcpy(&out, &v, sizeof(T));
    return out;
  }

  // An integer in [lo, hi]. REQUIRES: lo <= hi.
  int64_t IntInRange(int64_t lo, int64_t hi) {
    const uint64_t span = static_cast<uint64_t>(hi) - static_cast<uint64_t>(lo);
    if (span == 0) return lo;
    uint64_t v = 0;
    for (uint64_t s = span; s != 0; s >>= 8) v = (v << 8) | Byte();
    if (span != std::numeric_limits<uint64_t>::max()) v %= span + 1;
    return static_cast<int64_t>(static_cast<uint64_t>(lo) + v);
  }

  // A double in [lo, hi].
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * (static_cast<double>(Bits<uint16_t>()) / 65535.0);
  }

  // Mostly `lo..hi`, sometimes a value a validator must catch or a parser must survive:
  // NaN, +-inf, +-DBL_MAX, denormals, -0, or any bit pattern.
  double Double(double lo, double hi) {
    switch (Byte() % 16) {
      case 0:
        return std::numeric_limits<double>::quiet_NaN();
      case 1:
        return std::numeric_limits<double>::infinity();
      case 2:
        return -std::numeric_limits<double>::infinity();
      case 3:
        return std::numeric_limits<double>::max();
      case 4:
        return -std::numeric_limits<double>::max();
      case 5:
        return std::numeric_limits<double>::denorm_min();
      case 6:
        return -0.0;
      case 7:
        return Bits<double>();
      case 8:
        return Uniform(-1e6, 1e6);
      default:
        return Uniform(lo, hi);
    }
  }

  // A string of up to max_len bytes (any bytes, NUL included).
  std::string String(size_t max_len) {
    const size_t n = static_cast<size_t>(IntInRange(0, static_cast<int64_t>(max_len)));
    std::string s;
    for (size_t i = 0; i < n && !empty(); ++i) s.push_back(static_cast<char>(Byte()));
    return s;
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

}  // namespace cdkf::fuzz
