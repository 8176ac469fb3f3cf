#pragma once
// PNG files of the simulator's frames (8-bit RGB colour, 16-bit grey depth), written atomically.
// The rows are SUB-filtered; the noisy colour is deflated by zlib with Huffman coding only, the
// smooth depth by libdeflate when it is there (zlib otherwise), and the buffers are kept from
// frame to frame: about half the CPU time of OpenCV's encoder, for files of the same or smaller
// size (numbers in the .cpp). Without zlib's headers the io module's writers (OpenCV) do the
// work. Either way the pixels read back are the same. One writer per thread.
#include <memory>
#include <string>

#include "mapfuse/core/image.hpp"

namespace mapfuse::sim::detail {

class PngWriter {
 public:
  PngWriter();
  ~PngWriter();
  PngWriter(const PngWriter&) = delete;
  PngWriter& operator=(const PngWriter&) = delete;

  /// RGB, 8 bits per channel.
  void writeColor(const ColorImage& color, const std::string& path);
  /// 16-bit grey, raw = round(depth * units_per_metre), 0 where the depth is not finite or
  /// not positive (as io::writeDepthPng). Throws InputError when a depth does not fit 16 bits.
  void writeDepth(const DepthImage& depth, const std::string& path, double units_per_metre);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::sim::detail
