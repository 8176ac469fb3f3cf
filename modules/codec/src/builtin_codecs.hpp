#pragma once
// The built-in codecs (internal to the codec module; builtins.cpp registers them): one file each.
#include <string>

#include "mapfuse/codec/color_codec.hpp"
#include "mapfuse/codec/depth_codec.hpp"

namespace mapfuse::codec {

/// palette_rans8 has no parameters: its format is fixed (and pinned by tests).
struct NoParams {
  template <class V>
  void visit(V& /*v*/) {}
  std::string validate() const { return ""; }
};

/// palette_rans8 (src/palette_rans8.cpp), the default depth codec.
class PaletteRans8 final : public DepthCodec {
 public:
  using Params = NoParams;
  explicit PaletteRans8(Params = {}) {}
  const char* name() const override { return "palette_rans8"; }

 protected:
  std::vector<std::uint8_t> doEncode(const std::uint16_t* units, int width,
                                     int height) const override;
  DepthImage doDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                      double units_per_metre) const override;
};

struct PngParams {
  /// zlib level: 1 by measurement (`mapfuse bench codec`: higher levels cost encode time for
  /// a few percent).
  int compression = 1;
  template <class V>
  void visit(V& v) {
    v.param("compression", compression, "", "zlib level 0..9 of the PNG (1: fastest)");
  }
  std::string validate() const {
    return compression >= 0 && compression <= 9 ? "" : "compression must be in 0..9";
  }
};

/// 16-bit PNG depth (src/png_depth.cpp): the standard format any PNG reader decodes.
class PngDepth final : public DepthCodec {
 public:
  using Params = PngParams;
  explicit PngDepth(Params p = {}) : params_(p) {}
  const char* name() const override { return "png"; }

 protected:
  std::vector<std::uint8_t> doEncode(const std::uint16_t* units, int width,
                                     int height) const override;
  DepthImage doDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                      double units_per_metre) const override;

 private:
  Params params_;
};

struct JpegParams {
  /// 80 by measurement on the 7-Scenes kitchen (docs/distributed.md).
  int quality = 80;
  /// Huffman tables optimised for each image (libjpeg's optimize_coding): the same decoded
  /// pixels in 2-4 % fewer bytes, for an extra pass over the coefficients when encoding.
  bool optimize = false;
  template <class V>
  void visit(V& v) {
    v.param("quality", quality, "", "JPEG quality 1..100");
    v.param("optimize", optimize, "",
            "Huffman tables optimised per image: same pixels, 2-4 % fewer bytes");
  }
  std::string validate() const {
    return quality >= 1 && quality <= 100 ? "" : "quality must be in 1..100";
  }
};

/// Baseline JPEG through libjpeg (src/jpeg_color.cpp), the default colour codec.
class JpegColor final : public ColorCodec {
 public:
  using Params = JpegParams;
  explicit JpegColor(Params p = {}) : params_(p) {}
  const char* name() const override { return "jpeg"; }

 protected:
  std::vector<std::uint8_t> doEncode(const ColorImage& color) const override;
  ColorImage doDecode(const std::uint8_t* data, std::size_t size) const override;

 private:
  Params params_;
};

/// Lossless colour PNG (src/png_color.cpp).
class PngColor final : public ColorCodec {
 public:
  using Params = PngParams;
  explicit PngColor(Params p = {}) : params_(p) {}
  const char* name() const override { return "png"; }

 protected:
  std::vector<std::uint8_t> doEncode(const ColorImage& color) const override;
  ColorImage doDecode(const std::uint8_t* data, std::size_t size) const override;

 private:
  Params params_;
};

}  // namespace mapfuse::codec
