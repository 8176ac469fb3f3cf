// The public, non-virtual calls of the codec interfaces: the checks every format needs, then the
// implementation's protected virtual call.
#include <cmath>
#include <string>
#include <vector>

#include "mapfuse/codec/color_codec.hpp"
#include "mapfuse/codec/depth_codec.hpp"
#include "mapfuse/core/error.hpp"
#include "quantize.hpp"

namespace mapfuse::codec {

std::vector<std::uint8_t> DepthCodec::encode(const DepthImage& depth,
                                             double units_per_metre) const {
  if (!(units_per_metre > 0.0) || !std::isfinite(units_per_metre))
    throw InputError("keyframe depth: units per metre must be positive");
  if (depth.empty()) throw InputError("keyframe depth: empty image");
  // Kept per thread: a 640x480 frame's units allocated and freed per call fault their pages in
  // again every time (see rans.hpp's Workspace).
  thread_local std::vector<std::uint16_t> raw;
  detail::quantize(depth, units_per_metre, raw);
  return doEncode(raw.data(), depth.width(), depth.height());
}

DepthImage DepthCodec::decode(const std::uint8_t* data, std::size_t size, int width, int height,
                              double units_per_metre) const {
  // Bounded before anything is allocated: a corrupt or hostile keyframe must not make us reserve
  // gigabytes (fuzz finding keyframe_codec/huge-size-17s). 16 Mpixel is far above any RGB-D sensor.
  if (width <= 0 || height <= 0 || static_cast<long long>(width) * height > kMaxPixels)
    throw InputError("keyframe depth: bad size " + std::to_string(width) + "x" +
                     std::to_string(height));
  if (!(units_per_metre > 0.0) || !std::isfinite(units_per_metre))
    throw InputError("keyframe depth: units per metre must be positive");
  if (size == 0 || data == nullptr)
    throw InputError(std::string("keyframe depth (") + name() + "): no data");
  return doDecode(data, size, width, height, units_per_metre);
}

std::vector<std::uint8_t> ColorCodec::encode(const ColorImage& color) const {
  if (color.empty()) throw InputError("keyframe colour: empty image");
  return doEncode(color);
}

ColorImage ColorCodec::decode(const std::uint8_t* data, std::size_t size) const {
  if (size == 0 || data == nullptr)
    throw InputError(std::string("keyframe colour (") + name() + "): no data");
  return doDecode(data, size);
}

}  // namespace mapfuse::codec
