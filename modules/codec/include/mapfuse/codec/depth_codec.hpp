#pragma once
// Depth codecs of the keyframe codec (DESIGN §6): lossless formats for 16-bit depth units,
// plugins of the interface `depth_codec` (`mapfuse describe depth_codec`). Built-ins:
// `palette_rans8` (the default, src/palette_rans8.cpp) and `png` (16-bit PNG, src/png_depth.cpp).
//
// The public calls convert metres <-> units (round(z · units_per_metre), 0 = no measurement)
// and check what every format must; an implementation codes units only.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::codec {

class DepthCodec {
 public:
  static constexpr const char* kInterfaceName = "depth_codec";
  virtual ~DepthCodec() = default;

  /// Metres -> bytes, exact at `units_per_metre`. Throws InputError for depth beyond 16 bits.
  std::vector<std::uint8_t> encode(const DepthImage& depth, double units_per_metre) const;
  /// Bytes -> metres. Throws InputError naming the codec for corrupt or truncated data, or a
  /// size (at most 16 Mpixel) the data disagrees with; nothing is allocated before the size is
  /// checked.
  DepthImage decode(const std::uint8_t* data, std::size_t size, int width, int height,
                    double units_per_metre) const;

  /// The type name keyframes record (EncodedKeyframe::depth_codec), for messages.
  virtual const char* name() const = 0;

 protected:
  /// `units`: width × height values in scan order (0 = invalid).
  virtual std::vector<std::uint8_t> doEncode(const std::uint16_t* units, int width,
                                             int height) const = 0;
  /// `size` > 0, the size and units checked; returns metres (units / units_per_metre).
  virtual DepthImage doDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                              double units_per_metre) const = 0;
};

}  // namespace mapfuse::codec
