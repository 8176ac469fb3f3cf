#include "mapfuse/core/intrinsics.hpp"

#include <cmath>

namespace mapfuse {

std::string Intrinsics::validate() const {
  auto bad = [](double v) { return !std::isfinite(v); };
  if (bad(fx) || bad(fy) || bad(cx) || bad(cy)) return "intrinsics contain NaN or infinity";
  if (fx <= 0 || fy <= 0)
    return "focal lengths fx, fy must be > 0 (got fx=" + std::to_string(fx) +
           ", fy=" + std::to_string(fy) + ")";
  if (width <= 0 || height <= 0)
    return "image size must be > 0 (got " + std::to_string(width) + "x" + std::to_string(height) +
           ")";
  return "";
}

}  // namespace mapfuse
