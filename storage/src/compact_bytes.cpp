#include "compact_bytes.h"

#include <zlib.h>

#include <bit>
#include <cmath>
#include <limits>
#include <new>

namespace cdkf::storage::internal {

namespace {

constexpr double kPow10[10] = {1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
constexpr uint64_t kRawReal = 15;                     // a real's tag: the bit pattern follows
constexpr double kExactInteger = 9007199254740992.0;  // 2^53: doubles below are exact integers

}  // namespace

void ByteWriter::Real(double v) {
  // The fewest decimals d that give back v exactly: m and 10^d are exact doubles, so m / 10^d
  // is the correctly rounded quotient, the double that the decimal m * 10^-d parses to.
  if (std::isfinite(v) && !(v == 0 && std::signbit(v))) {
    for (int d = 0; d <= 9; ++d) {
      const double s = v * kPow10[d];
      if (!(std::fabs(s) < kExactInteger)) break;
      const double m = std::nearbyint(s);
      if ((d == 0 ? m : m / kPow10[d]) == v) {
        const int64_t mi = static_cast<int64_t>(m);
        const uint64_t z = (static_cast<uint64_t>(mi) << 1) ^ static_cast<uint64_t>(mi >> 63);
        Varint((z << 4) | static_cast<uint64_t>(d));
        return;
      }
    }
  }
  Varint(kRawReal);
  Fixed64(std::bit_cast<uint64_t>(v));
}

Status ByteReader::Corrupt(const std::string& why) const {
  return Status::Corruption(what_ + ": " + why + " (at byte " + std::to_string(pos_) + ")");
}

Status ByteReader::Varint(uint64_t* v, const char* field) {
  uint64_t out = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (pos_ >= in_.size()) return Corrupt(std::string("truncated while reading ") + field);
    const auto b = static_cast<unsigned char>(in_[pos_++]);
    if (shift == 63 && b > 1) return Corrupt(std::string(field) + " overflows 64 bits");
    out |= static_cast<uint64_t>(b & 0x7f) << shift;
    if ((b & 0x80) == 0) {
      *v = out;
      return Status::Ok();
    }
  }
  return Corrupt(std::string(field) + " is longer than 10 bytes");
}

Status ByteReader::Signed(int64_t* v, const char* field) {
  uint64_t z = 0;
  CDKF_RETURN_IF_ERROR(Varint(&z, field));
  *v = static_cast<int64_t>(z >> 1) ^ -static_cast<int64_t>(z & 1);
  return Status::Ok();
}

Status ByteReader::Int(int* v, int64_t lo, int64_t hi, const char* field) {
  int64_t s = 0;
  CDKF_RETURN_IF_ERROR(Signed(&s, field));
  if (s < lo || s > hi) {
    return Corrupt(std::string(field) + " " + std::to_string(s) + " is outside [" +
                   std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  *v = static_cast<int>(s);
  return Status::Ok();
}

Status ByteReader::Index(size_t* k, size_t n, const char* field) {
  uint64_t v = 0;
  CDKF_RETURN_IF_ERROR(Varint(&v, field));
  if (v >= n)
    return Corrupt(std::string(field) + " " + std::to_string(v) + " of " + std::to_string(n));
  *k = static_cast<size_t>(v);
  return Status::Ok();
}

Status ByteReader::Fixed64(uint64_t* v, const char* field) {
  if (in_.size() - pos_ < 8) return Corrupt(std::string("truncated while reading ") + field);
  uint64_t out = 0;
  for (int i = 0; i < 8; ++i)
    out |= static_cast<uint64_t>(static_cast<unsigned char>(in_[pos_ + i])) << (8 * i);
  pos_ += 8;
  *v = out;
  return Status::Ok();
}

Status ByteReader::Real(double* v, const char* field) {
  uint64_t u = 0;
  CDKF_RETURN_IF_ERROR(Varint(&u, field));
  if (u == kRawReal) {
    uint64_t bits = 0;
    CDKF_RETURN_IF_ERROR(Fixed64(&bits, field));
    *v = std::bit_cast<double>(bits);
    return Status::Ok();
  }
  const uint64_t d = u & 15;
  if (d > 9) return Corrupt(std::string(field) + " has the unknown tag " + std::to_string(d));
  const uint64_t z = u >> 4;
  const int64_t m = static_cast<int64_t>(z >> 1) ^ -static_cast<int64_t>(z & 1);
  *v = d == 0 ? static_cast<double>(m) : static_cast<double>(m) / kPow10[d];
  return Status::Ok();
}

Status ByteReader::Bytes(std::string* s, const char* field) {
  size_t n = 0;
  CDKF_RETURN_IF_ERROR(Count(&n, 1, field));
  s->assign(in_.data() + pos_, n);
  pos_ += n;
  return Status::Ok();
}

Status ByteReader::Count(size_t* n, size_t min_bytes, const char* field) {
  uint64_t v = 0;
  CDKF_RETURN_IF_ERROR(Varint(&v, field));
  const uint64_t rest = in_.size() - pos_;
  if (min_bytes > 0 ? v > rest / min_bytes : v > rest) {
    return Corrupt(std::string(field) + " announces " + std::to_string(v) +
                   " elements, more than the " + std::to_string(rest) + " remaining bytes hold");
  }
  *n = static_cast<size_t>(v);
  return Status::Ok();
}

Status ByteReader::ExpectEnd() const {
  if (pos_ != in_.size()) {
    return Corrupt(std::to_string(in_.size() - pos_) + " bytes left over after the last field");
  }
  return Status::Ok();
}

std::string Deflate(std::string_view raw) {
  ByteWriter w;
  w.Varint(raw.size());
  std::string out = w.Take();
  const size_t head = out.size();
  uLongf n = compressBound(static_cast<uLong>(raw.size()));
  out.resize(head + n);
  const int rc =
      compress2(reinterpret_cast<Bytef*>(out.data() + head), &n,
                reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size()), 6);
  // compress2 fails only without memory or with a buffer smaller than compressBound.
  if (rc != Z_OK) throw std::bad_alloc();
  out.resize(head + n);
  return out;
}

Result<std::string> Inflate(std::string_view deflated, size_t max_bytes, const std::string& what) {
  ByteReader r(deflated, what);
  uint64_t n = 0;
  CDKF_RETURN_IF_ERROR(r.Varint(&n, "the deflated length"));
  if (n > max_bytes) {
    return r.Corrupt("announces " + std::to_string(n) + " bytes, more than the " +
                     std::to_string(max_bytes) + " it may hold");
  }
  std::string out(static_cast<size_t>(n), '\0');
  uLongf got = static_cast<uLongf>(n);
  uLong used = static_cast<uLong>(deflated.size() - r.pos());
  const int rc = uncompress2(reinterpret_cast<Bytef*>(out.data()), &got,
                             reinterpret_cast<const Bytef*>(deflated.data() + r.pos()), &used);
  if (rc != Z_OK || got != n || used != deflated.size() - r.pos()) {
    return Status::Corruption(what + ": the deflated bytes do not inflate to the " +
                              std::to_string(n) + " bytes recorded (zlib: " +
                              (rc == Z_OK ? std::string("length differs") : std::to_string(rc)) +
                              ")");
  }
  return out;
}

}  // namespace cdkf::storage::internal
