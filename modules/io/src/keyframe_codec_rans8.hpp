#pragma once
// palette_rans8: palette ranks and eight-lane interleaved rANS (keyframe_codec_rans8.cpp).
// Internal to the io module; keyframe_codec.cpp wraps it in the depth container.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::io::detail {

/// Encodes 16-bit depth units (0 = invalid), width × height in scan order, and appends the body
/// to `out`.
void rans8Encode(const std::uint16_t* raw, int width, int height, std::vector<std::uint8_t>& out);

/// Decodes a body written by rans8Encode straight to metres (raw / units_per_metre). Throws
/// InputError naming what is wrong for corrupt or truncated data.
DepthImage rans8Decode(const std::uint8_t* data, std::size_t size, int width, int height,
                       double units_per_metre);

}  // namespace mapfuse::io::detail
