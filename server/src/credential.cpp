#include "credential.h"

#include <openssl/sha.h>

#include <random>

namespace cdkf::server {

namespace {

std::string Hex(const unsigned char* bytes, size_t n) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    out += kDigits[bytes[i] >> 4];
    out += kDigits[bytes[i] & 15];
  }
  return out;
}

}  // namespace

std::string NewCredential() {
  std::random_device rd;
  unsigned char bytes[16];
  for (size_t i = 0; i < sizeof bytes; i += 4) {
    const uint32_t r = rd();
    for (size_t k = 0; k < 4; ++k) bytes[i + k] = static_cast<unsigned char>(r >> (8 * k));
  }
  return Hex(bytes, sizeof bytes);
}

std::string CredentialDigest(std::string_view credential) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(credential.data()), credential.size(), digest);
  return Hex(digest, sizeof digest);
}

bool CredentialMatches(std::string_view credential, std::string_view digest) {
  const std::string d = CredentialDigest(credential);
  if (d.size() != digest.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < d.size(); ++i) diff |= static_cast<unsigned char>(d[i] ^ digest[i]);
  return diff == 0;
}

}  // namespace cdkf::server
