#pragma once
// Decoding of dataset images into core image types (OpenCV stays inside src/).
// Colour: 8-bit JPEG/PNG -> ColorImage in R, G, B order. Depth: 16-bit PNG -> DepthImage in metres,
// depth_m = raw / units_per_metre (TUM 5000, 7-Scenes and Redwood 1000); raw 0 and 65535 are
// "no measurement" and become 0. Every error is an IoError naming the file.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::io {

/// Expected image size in pixels; 0 means "any".
struct ImageSize {
  int width = 0;
  int height = 0;
  static ImageSize of(const Intrinsics& k) { return {k.width, k.height}; }
};

/// Raw depth units per metre of the common datasets.
inline constexpr double kTumDepthUnitsPerMetre = 5000.0;
inline constexpr double kMillimetreDepthUnitsPerMetre = 1000.0;  ///< 7-Scenes, Redwood, ICL-NUIM

/// Reads an 8-bit colour (or grey, replicated) JPEG/PNG. Throws IoError when the file is missing,
/// empty, not a decodable image, not 8-bit, or not of the expected size.
ColorImage readColorImage(const std::string& path, ImageSize expected = {});

/// Reads a single-channel 16-bit depth PNG and converts it to metres. Throws IoError when the file
/// is missing, empty, corrupt, 8-bit or multi-channel, or not of the expected size.
DepthImage readDepthImage(const std::string& path, double units_per_metre, ImageSize expected = {});

/// Decodes images like readColorImage / readDepthImage, keeping its scratch buffers (the file's
/// bytes and OpenCV's decoded matrix) from call to call. Fresh pages are expensive (a page fault
/// each 4 KiB): reusing ~1.5 MB of scratch per RGB-D frame cuts decode CPU time noticeably.
/// One per grabber; not thread-safe.
class ImageDecoder {
 public:
  ImageDecoder();
  ~ImageDecoder();
  ImageDecoder(ImageDecoder&&) noexcept;
  ImageDecoder& operator=(ImageDecoder&&) noexcept;

  ColorImage readColor(const std::string& path, ImageSize expected = {});
  DepthImage readDepth(const std::string& path, double units_per_metre, ImageSize expected = {});
  /// The same for PNG/JPEG bytes held in memory (an image inside a recording); `source` names
  /// them in errors ("recording.bag: topic /camera/rgb/image_color, message 12").
  ColorImage decodeColor(const std::uint8_t* data, std::size_t size, const std::string& source,
                         ImageSize expected = {});
  DepthImage decodeDepth(const std::uint8_t* data, std::size_t size, double units_per_metre,
                         const std::string& source, ImageSize expected = {});

 private:
  ColorImage toColor(const std::string& source, ImageSize expected);
  DepthImage toDepth(const std::string& source, double units_per_metre, ImageSize expected);
  struct Scratch;
  std::unique_ptr<Scratch> scratch_;
};

/// Writes a depth image as a 16-bit PNG (raw = round(depth * units_per_metre), invalid -> 0),
/// atomically. Throws InputError when a depth does not fit into 16 bits.
void writeDepthPng(const DepthImage& depth, const std::string& path, double units_per_metre);
/// Writes a colour image as PNG or JPEG (by the extension of `path`), atomically.
void writeColorImage(const ColorImage& color, const std::string& path);

}  // namespace mapfuse::io
