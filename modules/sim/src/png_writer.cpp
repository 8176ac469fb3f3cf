#include "png_writer.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <new>
#include <vector>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/depth_units.hpp"
#include "mapfuse/io/image_io.hpp"

#if MAPFUSE_SIM_HAVE_ZLIB
#include <zlib.h>
#endif
#if MAPFUSE_SIM_HAVE_LIBDEFLATE
#include <libdeflate.h>
#endif

namespace mapfuse::sim::detail {

#if MAPFUSE_SIM_HAVE_ZLIB

namespace {

void put32(std::string& out, std::size_t at, std::uint32_t v) {
  out[at] = static_cast<char>(v >> 24);
  out[at + 1] = static_cast<char>(v >> 16);
  out[at + 2] = static_cast<char>(v >> 8);
  out[at + 3] = static_cast<char>(v);
}

}  // namespace

// Measured on the room's frames (one core, ms per 640x480 frame, file bytes):
//   colour (noisy, SUB-filtered): zlib level 1 Huffman-only 6.7 ms 542 kB, zlib level 1 RLE
//     (OpenCV's default) 7.6 ms 542 kB, libdeflate level 1 8.9 ms 567 kB;
//   depth (smooth, SUB-filtered): libdeflate level 1 3.3 ms 181 kB, zlib level 1 RLE 6.0 ms
//     247 kB, zlib Huffman-only 5.2 ms 235 kB.
// Noise leaves the colour with few repeats worth finding, so entropy coding alone does best.
struct PngWriter::Impl {
  z_stream zs{};
#if MAPFUSE_SIM_HAVE_LIBDEFLATE
  libdeflate_compressor* compressor = nullptr;
#endif
  std::vector<std::uint8_t> filtered;  ///< rows, each a filter byte and the SUB-filtered samples
  std::string file;

  Impl() {
    if (deflateInit2(&zs, 1, Z_DEFLATED, 15, 8, Z_HUFFMAN_ONLY) != Z_OK) throw std::bad_alloc();
#if MAPFUSE_SIM_HAVE_LIBDEFLATE
    compressor = libdeflate_alloc_compressor(1);
    if (!compressor) {
      deflateEnd(&zs);
      throw std::bad_alloc();
    }
#endif
  }
  ~Impl() {
    deflateEnd(&zs);
#if MAPFUSE_SIM_HAVE_LIBDEFLATE
    libdeflate_free_compressor(compressor);
#endif
  }

  /// Deflates `filtered` (a zlib stream) into file at `at` (IDAT's data); returns its length.
  std::size_t compress(bool smooth, std::size_t at, const std::string& path) {
#if MAPFUSE_SIM_HAVE_LIBDEFLATE
    if (smooth) {
      const std::size_t bound = libdeflate_zlib_compress_bound(compressor, filtered.size());
      file.resize(at + bound + 16);  // and the CRC and IEND after it
      const std::size_t n = libdeflate_zlib_compress(compressor, filtered.data(), filtered.size(),
                                                     file.data() + at, bound);
      if (n == 0) throw IoError("cannot encode PNG for '" + path + "'");
      return n;
    }
#endif
    const int strategy = smooth ? Z_RLE : Z_HUFFMAN_ONLY;
    if (deflateReset(&zs) != Z_OK || deflateParams(&zs, 1, strategy) != Z_OK)
      throw IoError("cannot encode PNG for '" + path + "'");
    const std::size_t bound = deflateBound(&zs, filtered.size());
    file.resize(at + bound + 16);  // and the CRC and IEND after it
    zs.next_in = filtered.data();
    zs.avail_in = static_cast<uInt>(filtered.size());
    zs.next_out = reinterpret_cast<Bytef*>(file.data() + at);
    zs.avail_out = static_cast<uInt>(bound);
    if (deflate(&zs, Z_FINISH) != Z_STREAM_END)
      throw IoError("cannot encode PNG for '" + path + "'");
    return bound - zs.avail_out;
  }

  /// Assembles signature, IHDR, one IDAT with the deflated rows and IEND, and writes the file.
  void write(int width, int height, int bit_depth, int colour_type, bool smooth,
             const std::string& path) {
    static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    file.resize(8 + 25);
    std::memcpy(file.data(), kSignature, 8);
    std::size_t at = 8;
    // A chunk's data is in place at at + 8; its length, type and CRC go around it.
    auto chunk = [&](const char* type, std::size_t length) {
      put32(file, at, static_cast<std::uint32_t>(length));
      std::memcpy(file.data() + at + 4, type, 4);
      const auto* bytes = reinterpret_cast<const Bytef*>(file.data() + at + 4);
      put32(file, at + 8 + length,
            static_cast<std::uint32_t>(crc32(0L, bytes, static_cast<uInt>(length + 4))));
      at += 12 + length;
    };
    put32(file, at + 8, static_cast<std::uint32_t>(width));
    put32(file, at + 12, static_cast<std::uint32_t>(height));
    file[at + 16] = static_cast<char>(bit_depth);
    file[at + 17] = static_cast<char>(colour_type);
    file[at + 18] = file[at + 19] = file[at + 20] = 0;  // deflate, adaptive filters, no interlace
    chunk("IHDR", 13);
    chunk("IDAT", compress(smooth, at + 8, path));
    chunk("IEND", 0);
    file.resize(at);
    writeFileAtomically(path, file);
  }
};

PngWriter::PngWriter() : impl_(new Impl) {}
PngWriter::~PngWriter() = default;

void PngWriter::writeColor(const ColorImage& color, const std::string& path) {
  const int w = color.width(), h = color.height();
  const std::size_t stride = static_cast<std::size_t>(w) * 3 + 1;
  impl_->filtered.resize(stride * h);
  for (int v = 0; v < h; ++v) {
    const std::uint8_t* src = color.row(v);
    std::uint8_t* dst = impl_->filtered.data() + stride * v;
    dst[0] = 1;  // SUB: each sample minus the same channel of the pixel to its left
    for (int i = 0; i < 3 && i < 3 * w; ++i) dst[1 + i] = src[i];
    for (int i = 3; i < 3 * w; ++i) dst[1 + i] = static_cast<std::uint8_t>(src[i] - src[i - 3]);
  }
  impl_->write(w, h, 8, 2, false, path);
}

void PngWriter::writeDepth(const DepthImage& depth, const std::string& path,
                           double units_per_metre) {
  const int w = depth.width(), h = depth.height();
  const std::size_t stride = static_cast<std::size_t>(w) * 2 + 1;
  impl_->filtered.resize(stride * h);
  for (int v = 0; v < h; ++v) {
    const float* src = depth.row(v);
    std::uint8_t* dst = impl_->filtered.data() + stride * v;
    dst[0] = 1;  // SUB on the big-endian bytes: minus the byte two to the left
    std::uint16_t prev = 0;
    for (int u = 0; u < w; ++u) {
      const std::uint16_t value = io::depthToRawUnits(src[u], units_per_metre, u, v, path);
      dst[1 + 2 * u] = static_cast<std::uint8_t>((value >> 8) - (prev >> 8));
      dst[2 + 2 * u] = static_cast<std::uint8_t>((value & 0xff) - (prev & 0xff));
      prev = value;
    }
  }
  impl_->write(w, h, 16, 0, true, path);
}

#else  // no zlib headers: OpenCV through the io module

struct PngWriter::Impl {};
PngWriter::PngWriter() : impl_(new Impl) {}
PngWriter::~PngWriter() = default;

void PngWriter::writeColor(const ColorImage& color, const std::string& path) {
  io::writeColorImage(color, path);
}

void PngWriter::writeDepth(const DepthImage& depth, const std::string& path,
                           double units_per_metre) {
  io::writeDepthPng(depth, path, units_per_metre);
}

#endif

}  // namespace mapfuse::sim::detail
