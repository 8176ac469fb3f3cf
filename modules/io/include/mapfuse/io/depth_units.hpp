#pragma once
// Depth in metres -> the raw units of a 16-bit depth PNG, the one rule of every depth writer
// (io::writeDepthPng, the simulator's PNG writer): raw = round(depth * units_per_metre), an invalid
// reading (NaN, <= 0) -> 0, and a depth that does not fit 16 bits is an error naming the file.
#include <cmath>
#include <cstdint>
#include <string>

#include "mapfuse/core/error.hpp"

namespace mapfuse::io {

/// Throws InputError naming `path` and the pixel (u, v) when the depth does not fit.
inline std::uint16_t depthToRawUnits(float depth_m, double units_per_metre, int u, int v,
                                     const std::string& path) {
  const double raw =
      std::isfinite(depth_m) && depth_m > 0 ? std::round(depth_m * units_per_metre) : 0.0;
  if (raw >= 65535.0)
    throw InputError("depth " + std::to_string(depth_m) + " m at pixel (" + std::to_string(u) +
                     ", " + std::to_string(v) + ") does not fit a 16-bit PNG for '" + path + "'");
  return static_cast<std::uint16_t>(raw);
}

}  // namespace mapfuse::io
