#pragma once
// Metres <-> 16-bit depth units (internal): round(z · units_per_metre), 0 = no measurement.
#include <cstdint>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::codec::detail {

/// Metres -> units in `raw` (resized); NaN, infinities and z <= 0 -> 0. Throws InputError for a
/// value beyond 65535 units.
void quantize(const DepthImage& depth, double units_per_metre, std::vector<std::uint16_t>& raw);

/// Units -> metres (raw / units_per_metre, in float as the decoders compute it).
DepthImage dequantize(const std::uint16_t* raw, int width, int height, double units_per_metre);

}  // namespace mapfuse::codec::detail
