// The byte-level pieces of the store's compact encodings (input_codec.h, track_codec.h):
// varints, zigzag integers, reals as short decimals, and zlib's deflate with a bounded inflate.
// Internal to storage/.
//
//   varint   unsigned LEB128: 7 bits a byte, least significant first, high bit = more follows
//   zigzag   a signed integer as a varint of (v << 1) ^ (v >> 63): small magnitudes stay short
//   real     a varint u: u & 15 = d <= 9: the value is m / 10^d with m = zigzag-decoded u >> 4
//            (exactly the double the decimal m * 10^-d parses to); u = 15: the IEEE-754 bit
//            pattern follows, 8 bytes little-endian (any double: -0, a value without a short
//            decimal, non-finite). Lossless for every double.
//   deflated varint:raw length, then the zlib stream of the raw bytes
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "cdkf/status.h"

namespace cdkf::storage::internal {

class ByteWriter {
 public:
  void Varint(uint64_t v) {
    while (v >= 0x80) {
      out_ += static_cast<char>((v & 0x7f) | 0x80);
      v >>= 7;
    }
    out_ += static_cast<char>(v);
  }
  void Signed(int64_t v) {
    Varint((static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63));
  }
  void Fixed64(uint64_t v) {
    for (int i = 0; i < 8; ++i) out_ += static_cast<char>((v >> (8 * i)) & 0xff);
  }
  void Real(double v);
  void Bytes(std::string_view s) {
    Varint(s.size());
    out_ += s;
  }
  const std::string& bytes() const { return out_; }
  std::string Take() { return std::move(out_); }

 private:
  std::string out_;
};

// Reads what ByteWriter wrote; every read is bounded by the bytes there are, and an error names
// the encoding (`what`), the byte offset and the field.
class ByteReader {
 public:
  ByteReader(std::string_view in, std::string what) : in_(in), what_(std::move(what)) {}

  Status Varint(uint64_t* v, const char* field);
  Status Signed(int64_t* v, const char* field);
  // A varint that must fit in an int and be within [lo, hi].
  Status Int(int* v, int64_t lo, int64_t hi, const char* field);
  Status Fixed64(uint64_t* v, const char* field);
  // A varint that must index a table of `n` entries: "<field> K of N" when it does not.
  Status Index(size_t* k, size_t n, const char* field);
  Status Real(double* v, const char* field);
  Status Bytes(std::string* s, const char* field);
  // A count of elements of at least `min_bytes` bytes each: refused when the rest cannot hold
  // them, so a corrupt count never makes a reader allocate.
  Status Count(size_t* n, size_t min_bytes, const char* field);
  Status ExpectEnd() const;

  Status Corrupt(const std::string& why) const;
  size_t pos() const { return pos_; }

 private:
  std::string_view in_;
  std::string what_;
  size_t pos_ = 0;
};

// zlib's deflate (level 6) of `raw`, after its length.
std::string Deflate(std::string_view raw);
// The bytes Deflate was given. Corruption naming `what` when the stream does not inflate, its
// length differs from the one recorded, or that length exceeds `max_bytes`.
Result<std::string> Inflate(std::string_view deflated, size_t max_bytes, const std::string& what);

}  // namespace cdkf::storage::internal
