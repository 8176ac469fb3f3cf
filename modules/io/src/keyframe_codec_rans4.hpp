#pragma once
// palette_rans4: the keyframe codec's default lossless depth coder (keyframe_codec_rans4.cpp).
// Internal to the io module; keyframe_codec.cpp wraps it in the depth container.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::io::detail {

/// Encodes 16-bit depth units (0 = invalid), width × height in scan order, and appends the body
/// to `out`.
void rans4Encode(const std::uint16_t* raw, int width, int height, std::vector<std::uint8_t>& out);

/// Decodes a body written by rans4Encode straight to metres (raw / units_per_metre). Throws
/// InputError naming what is wrong for corrupt or truncated data.
DepthImage rans4Decode(const std::uint8_t* data, std::size_t size, int width, int height,
                       double units_per_metre);

}  // namespace mapfuse::io::detail
