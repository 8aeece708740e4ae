#include "cdkf/dataset/sha256.h"

#include <openssl/evp.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace cdkf::dataset {

namespace {

std::string Hex(const unsigned char* digest, unsigned int n) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * n);
  for (unsigned int i = 0; i < n; ++i) {
    out += kDigits[digest[i] >> 4];
    out += kDigits[digest[i] & 15];
  }
  return out;
}

struct CtxFree {
  void operator()(EVP_MD_CTX* c) const { EVP_MD_CTX_free(c); }
};
struct FileClose {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

std::string Sha256Hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  // EVP_Digest fails only when OpenSSL cannot allocate its context: a programmer-visible abort
  // would be wrong for a record, so an empty digest says it.
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &n, EVP_sha256(), nullptr) != 1) return "";
  return Hex(digest, n);
}

Result<std::string> FileSha256(const std::string& path, int64_t max_bytes) {
  std::unique_ptr<std::FILE, FileClose> f(std::fopen(path.c_str(), "rb"));
  if (!f) return Status::IoError(path + ": cannot open: " + std::strerror(errno));
  std::unique_ptr<EVP_MD_CTX, CtxFree> ctx(EVP_MD_CTX_new());
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) {
    return Status::Internal(path + ": SHA-256: OpenSSL could not start a digest");
  }
  std::array<char, 1 << 16> buf{};
  int64_t total = 0;
  while (true) {
    const size_t n = std::fread(buf.data(), 1, buf.size(), f.get());
    if (n > 0) {
      total += static_cast<int64_t>(n);
      if (total > max_bytes) {
        return Status::IoError(path + ": more than " + std::to_string(max_bytes) +
                               " bytes: not a weights file");
      }
      EVP_DigestUpdate(ctx.get(), buf.data(), n);
    }
    if (n < buf.size()) {
      if (std::ferror(f.get())) return Status::IoError(path + ": read failed");
      break;
    }
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx.get(), digest, &len) != 1) {
    return Status::Internal(path + ": SHA-256: OpenSSL could not finish the digest");
  }
  return Hex(digest, len);
}

}  // namespace cdkf::dataset
