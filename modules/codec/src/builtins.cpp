#include "mapfuse/codec/builtins.hpp"

#include "builtin_codecs.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse::codec {

void registerBuiltins(PluginRegistry& registry) {
  auto& depth = registry.of<DepthCodec>();
  depth.add<PaletteRans8>("palette_rans8",
                          "lossless depth: palette ranks, median predictor, 8-lane rANS (default)");
  depth.add<PngDepth>("png", "lossless depth as a standard 16-bit PNG (OpenCV)");
  auto& color = registry.of<ColorCodec>();
  color.add<JpegColor>("jpeg", "baseline JPEG colour through libjpeg (default)");
  color.add<PngColor>("png", "lossless colour PNG (OpenCV)");
}

}  // namespace mapfuse::codec
