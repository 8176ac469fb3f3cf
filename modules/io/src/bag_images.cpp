// sensor_msgs/Image and CompressedImage -> core images, for both bag formats (bag_reader.hpp).
#include <cmath>
#include <cstring>

#include "bag_reader.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::io::detail {
namespace {

std::string sizeText(std::uint32_t w, std::uint32_t h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

/// Checks the raw image's size fields against the data and the intrinsics' image size.
void checkRaw(const BagImage& m, std::uint32_t bytes_per_pixel, ImageSize expected,
              const std::string& source, const char* what) {
  if (m.width == 0 || m.height == 0)
    throw IoError(source + ": " + what + " is " + sizeText(m.width, m.height) + " pixels");
  if ((expected.width > 0 && m.width != static_cast<std::uint32_t>(expected.width)) ||
      (expected.height > 0 && m.height != static_cast<std::uint32_t>(expected.height)))
    throw IoError(source + ": " + what + " is " + sizeText(m.width, m.height) +
                  " pixels, expected " +
                  sizeText(static_cast<std::uint32_t>(expected.width),
                           static_cast<std::uint32_t>(expected.height)) +
                  " (the intrinsics' image size)");
  if (std::uint64_t{m.step} < std::uint64_t{m.width} * bytes_per_pixel)
    throw IoError(source + ": " + what + " row step " + std::to_string(m.step) +
                  " bytes is shorter than a row of " + std::to_string(m.width) + " pixels");
  if (m.data.size() < std::uint64_t{m.step} * m.height)
    throw IoError(source + ": " + what + " holds " + std::to_string(m.data.size()) +
                  " bytes, its size says " + std::to_string(std::uint64_t{m.step} * m.height) +
                  " (a truncated message)");
}

bool contains(const std::string& s, const char* part) {
  return s.find(part) != std::string::npos;
}

/// compressed_depth_image_transport's header before the PNG: int32 format, float32 quantisation
/// parameters A and B (inverse depth: raw = A / depth + B for 32FC1).
constexpr std::size_t kCompressedDepthHeader = 12;

DepthImage compressedDepth(const BagImage& m, double units_per_m, ImageDecoder& decoder,
                           ImageSize expected, const std::string& source) {
  if (!contains(m.encoding, "compressedDepth")) {  // image_transport "png" on a 16UC1 image
    if (!contains(m.encoding, "png"))
      throw IoError(source + ": compressed depth format '" + m.encoding +
                    "' is not supported (compressedDepth PNG, or PNG of 16-bit depth)");
    return decoder.decodeDepth(m.data.data(), m.data.size(), units_per_m, source, expected);
  }
  if (contains(m.encoding, "rvl"))
    throw IoError(source + ": compressed depth format '" + m.encoding +
                  "' is not supported (compressedDepth PNG only, not RVL)");
  if (m.data.size() <= kCompressedDepthHeader)
    throw IoError(source + ": compressedDepth message of " + std::to_string(m.data.size()) +
                  " bytes has no image after its 12-byte header");
  const std::uint8_t* png = m.data.data() + kCompressedDepthHeader;
  const std::size_t png_size = m.data.size() - kCompressedDepthHeader;
  if (m.encoding.rfind("32FC1", 0) != 0)  // 16UC1: the PNG holds the raw units
    return decoder.decodeDepth(png, png_size, units_per_m, source, expected);
  float quant[2];
  std::memcpy(quant, m.data.data() + 4, sizeof(quant));
  // The PNG holds raw = A / depth + B; decode it as units (scale 1) and invert per pixel.
  DepthImage raw = decoder.decodeDepth(png, png_size, 1.0, source, expected);
  for (std::size_t i = 0; i < raw.pixelCount(); ++i) {
    float& d = raw.data()[i];
    const float denominator = d - quant[1];
    d = d > 0 && denominator > 0 ? quant[0] / denominator : 0.0f;
  }
  return raw;
}

}  // namespace

ColorImage bagColorImage(const BagImage& m, ImageDecoder& decoder, ImageSize expected,
                         const std::string& source) {
  if (m.compressed) {
    if (!contains(m.encoding, "jpeg") && !contains(m.encoding, "png") && !m.encoding.empty())
      throw IoError(source + ": compressed colour format '" + m.encoding +
                    "' is not supported (jpeg, png)");
    return decoder.decodeColor(m.data.data(), m.data.size(), source, expected);
  }
  int channels = 0;
  bool bgr = false;
  if (m.encoding == "rgb8") channels = 3;
  if (m.encoding == "bgr8") channels = 3, bgr = true;
  if (m.encoding == "rgba8") channels = 4;
  if (m.encoding == "bgra8") channels = 4, bgr = true;
  if (m.encoding == "mono8" || m.encoding == "8UC1") channels = 1;
  if (channels == 0)
    throw IoError(source + ": colour encoding '" + m.encoding +
                  "' is not supported (rgb8, bgr8, rgba8, bgra8, mono8)");
  checkRaw(m, static_cast<std::uint32_t>(channels), expected, source, "colour image");
  ColorImage out(static_cast<int>(m.width), static_cast<int>(m.height));
  for (int v = 0; v < out.height(); ++v) {
    const std::uint8_t* src = m.data.data() + static_cast<std::size_t>(v) * m.step;
    std::uint8_t* dst = out.row(v);
    for (int u = 0; u < out.width(); ++u) {
      const std::uint8_t* p = src + u * channels;
      if (channels == 1) {
        dst[3 * u] = dst[3 * u + 1] = dst[3 * u + 2] = p[0];
      } else {
        dst[3 * u] = p[bgr ? 2 : 0];
        dst[3 * u + 1] = p[1];
        dst[3 * u + 2] = p[bgr ? 0 : 2];
      }
    }
  }
  return out;
}

DepthImage bagDepthImage(const BagImage& m, double units_per_m, ImageDecoder& decoder,
                         ImageSize expected, const std::string& source) {
  if (m.compressed) return compressedDepth(m, units_per_m, decoder, expected, source);
  const bool u16 = m.encoding == "16UC1" || m.encoding == "mono16";
  if (!u16 && m.encoding != "32FC1")
    throw IoError(source + ": depth encoding '" + m.encoding +
                  "' is not supported (16UC1 or mono16 in depth units, 32FC1 in metres)");
  checkRaw(m, u16 ? 2 : 4, expected, source, "depth image");
  DepthImage out(static_cast<int>(m.width), static_cast<int>(m.height));
  // The same arithmetic as a 16-bit depth PNG (image_io.cpp), so a bag written from a folder's
  // PNGs yields the folder's depth bit for bit; 0 and 65535 are "no measurement".
  const float scale = static_cast<float>(1.0 / units_per_m);
  for (int v = 0; v < out.height(); ++v) {
    const std::uint8_t* src = m.data.data() + static_cast<std::size_t>(v) * m.step;
    float* dst = out.row(v);
    for (int u = 0; u < out.width(); ++u) {
      if (u16) {
        const std::uint8_t* p = src + 2 * u;
        const std::uint16_t raw = m.big_endian ? static_cast<std::uint16_t>((p[0] << 8) | p[1])
                                               : static_cast<std::uint16_t>((p[1] << 8) | p[0]);
        dst[u] = (raw == 0 || raw == 0xFFFF) ? 0.0f : static_cast<float>(raw) * scale;
      } else {
        std::uint8_t b[4];
        std::memcpy(b, src + 4 * u, 4);
        if (m.big_endian) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
        float z;
        std::memcpy(&z, b, 4);
        dst[u] = std::isfinite(z) && z > 0 ? z : 0.0f;
      }
    }
  }
  return out;
}

std::string rosOneTypeName(const std::string& type) {
  const auto at = type.find("/msg/");
  return at == std::string::npos ? type : type.substr(0, at) + "/" + type.substr(at + 5);
}

Eigen::Quaterniond rosQuaternion(double x, double y, double z, double w, const std::string& where) {
  const Eigen::Quaterniond q(w, x, y, z);
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-9)
    throw IoError(where + ": orientation quaternion (" + std::to_string(x) + ", " +
                  std::to_string(y) + ", " + std::to_string(z) + ", " + std::to_string(w) +
                  ") is not a rotation");
  return q.normalized();
}

}  // namespace mapfuse::io::detail
