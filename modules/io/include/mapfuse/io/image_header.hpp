#pragma once
// The size a PNG (IHDR) or JPEG (SOFn) states in its header, read without decoding (OpenCV 4.6
// has no header-only call): image reading and the keyframe codec check it before a decoder
// allocates what a header claims (src/image_io.cpp).
#include <cstddef>
#include <cstdint>

namespace mapfuse::io::detail {

struct EncodedSize {
  enum Kind { kOther, kRead, kCorrupt } kind;  // not PNG/JPEG; size read; PNG/JPEG without one
  std::uint32_t width = 0, height = 0;
};
EncodedSize encodedImageSize(const std::uint8_t* data, std::size_t size);

}  // namespace mapfuse::io::detail
