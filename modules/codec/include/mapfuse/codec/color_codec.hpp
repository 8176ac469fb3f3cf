#pragma once
// Colour codecs of the keyframe codec: plugins of the interface `color_codec`
// (`mapfuse describe color_codec`). Built-ins: `jpeg` (the default, libjpeg, src/jpeg_color.cpp)
// and `png` (lossless, src/png_color.cpp). Images are R, G, B.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::codec {

class ColorCodec {
 public:
  static constexpr const char* kInterfaceName = "color_codec";
  virtual ~ColorCodec() = default;

  /// Throws InputError for an empty image or when the library fails.
  std::vector<std::uint8_t> encode(const ColorImage& color) const;
  /// Throws InputError naming the problem for no data, corrupt or truncated data, or a stated
  /// size above 16 Mpixel (checked from the header, before the image is allocated).
  ColorImage decode(const std::uint8_t* data, std::size_t size) const;

  /// The type name keyframes record (EncodedKeyframe::color_codec), for messages.
  virtual const char* name() const = 0;

 protected:
  virtual std::vector<std::uint8_t> doEncode(const ColorImage& color) const = 0;
  virtual ColorImage doDecode(const std::uint8_t* data, std::size_t size) const = 0;
};

/// At most 16 Mpixel per image (depth or colour): far above any RGB-D sensor, and decoded in
/// seconds even under sanitizers.
constexpr long long kMaxPixels = 1ll << 24;

}  // namespace mapfuse::codec
