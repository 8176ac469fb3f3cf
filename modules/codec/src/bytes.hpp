// Byte-level helpers of the depth codecs: little-endian u32, LEB128 varints, zigzag residuals, and
// a bounds-checked reader whose errors name the codec ("<what>: truncated data").
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/core/error.hpp"

namespace mapfuse::codec::detail {

inline void putU32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
}

inline void putVarint(std::vector<std::uint8_t>& out, std::uint32_t v) {
  while (v >= 0x80u) {
    out.push_back(static_cast<std::uint8_t>(v | 0x80u));
    v >>= 7;
  }
  out.push_back(static_cast<std::uint8_t>(v));
}

inline std::uint32_t zigzag(std::int32_t r) {
  return (static_cast<std::uint32_t>(r) << 1) ^ static_cast<std::uint32_t>(r >> 31);
}
inline std::int32_t unzigzag(std::uint32_t z) {
  return static_cast<std::int32_t>(z >> 1) ^ -static_cast<std::int32_t>(z & 1u);
}

/// Reads bytes, u32 and varints; `what` (kept by reference: it must outlive the reader) prefixes
/// every InputError.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size, const std::string& what)
      : p_(data), end_(data + size), what_(what) {}
  std::uint32_t varint() {
    std::uint32_t v = 0;
    for (int shift = 0; shift <= 28; shift += 7) {
      const std::uint32_t b = byte();
      v |= (b & 0x7fu) << shift;
      if (!(b & 0x80u)) return v;
    }
    throw InputError(what_ + ": corrupt data (varint too long)");
  }
  std::uint32_t byte() {
    if (p_ >= end_) throw InputError(what_ + ": truncated data");
    return *p_++;
  }
  std::uint32_t u32() {
    std::uint32_t v = byte();
    v |= byte() << 8;
    v |= byte() << 16;
    return v | byte() << 24;
  }
  const std::uint8_t* position() const { return p_; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  ByteReader sub(std::size_t n) {
    if (n > remaining()) throw InputError(what_ + ": truncated data");
    ByteReader r(p_, n, what_);
    p_ += n;
    return r;
  }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  const std::string& what_;
};

}  // namespace mapfuse::codec::detail
