#include "mapfuse/io/image_io.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/depth_units.hpp"
#include "mapfuse/io/image_header.hpp"

namespace mapfuse::io::detail {

EncodedSize encodedImageSize(const std::uint8_t* data, std::size_t size) {
  const auto be16 = [&](std::size_t at) { return (data[at] << 8) | data[at + 1]; };
  const auto be32 = [&](std::size_t at) {
    return (std::uint32_t{data[at]} << 24) | (std::uint32_t{data[at + 1]} << 16) |
           (std::uint32_t{data[at + 2]} << 8) | std::uint32_t{data[at + 3]};
  };
  static const std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size >= 8 && std::memcmp(data, kPng, 8) == 0) {
    // The first chunk must be IHDR: length 13, "IHDR", width, height (big-endian).
    if (size < 24 || std::memcmp(data + 12, "IHDR", 4) != 0) return {EncodedSize::kCorrupt};
    return {EncodedSize::kRead, be32(16), be32(20)};
  }
  if (size >= 2 && data[0] == 0xFF && data[1] == 0xD8) {
    // Walk the marker segments to the frame header (SOFn), as libjpeg does: bytes between
    // segments are skipped up to the next 0xFF, fill bytes 0xFF are skipped.
    std::size_t at = 2;
    while (at < size) {
      while (at < size && data[at] != 0xFF) ++at;
      while (at < size && data[at] == 0xFF) ++at;
      if (at >= size) break;
      const std::uint8_t marker = data[at++];
      if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;
      if (marker == 0xD9 || marker == 0xDA) break;  // end of image or scan before a frame
      if (at + 2 > size) break;
      const std::size_t length = static_cast<std::size_t>(be16(at));
      if (length < 2) break;
      const bool sof =
          marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) {
        if (length < 7 || at + 7 > size) break;
        return {EncodedSize::kRead, static_cast<std::uint32_t>(be16(at + 5)),
                static_cast<std::uint32_t>(be16(at + 3))};
      }
      at += length;
    }
    return {EncodedSize::kCorrupt};
  }
  return {EncodedSize::kOther};
}

}  // namespace mapfuse::io::detail

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

/// 16 Mpixel: above any RGB-D camera (a 4096x3072 colour image is 12.6 Mpixel), and decoded in
/// seconds even under sanitizers.
constexpr long long kMaxImagePixels = 1ll << 24;

std::string sizeText(int w, int h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

/// Checks existence and size before OpenCV sees the file, so the message says what is wrong.
void checkReadable(const std::string& path, const char* what) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw IoError(std::string("cannot read ") + what + " '" + path + "': file does not exist");
  if (!fs::is_regular_file(path, ec))
    throw IoError(std::string("cannot read ") + what + " '" + path + "': not a regular file");
  if (fs::file_size(path, ec) == 0)
    throw IoError(std::string("cannot read ") + what + " '" + path + "': file is empty (0 bytes)");
}

/// Refuses anything but a PNG or JPEG, and a PNG or JPEG whose header states a size other than
/// the expected one or above kMaxImagePixels, before OpenCV allocates and decodes it: a 522-byte
/// JPEG claiming 12096x14895 pixels took 128 s and 1.3 GB in cv::imdecode (fuzz finding
/// image/decode-bomb-128s). Other formats are refused because cv::imdecode hands bytes to the
/// first codec whose signature matches, and some of Debian's (GDCM for DICOM, "DICM" at byte
/// 128) abort the process on a malformed file (fuzz finding image/dicom-assert-abort).
void checkHeaderSize(const uchar* data, std::size_t bytes, ImageSize expected,
                     const std::string& path, const char* what) {
  const auto s = detail::encodedImageSize(data, bytes);
  if (s.kind == detail::EncodedSize::kOther)
    throw IoError(std::string("cannot read ") + what + " '" + path +
                  "': not a PNG or JPEG file (the image formats mapfuse reads)");
  if (s.kind == detail::EncodedSize::kCorrupt)
    throw IoError(std::string("cannot read ") + what + " '" + path +
                  "': corrupt PNG/JPEG (no image header)");
  const std::string size = std::to_string(s.width) + "x" + std::to_string(s.height);
  if ((expected.width > 0 && s.width != static_cast<std::uint32_t>(expected.width)) ||
      (expected.height > 0 && s.height != static_cast<std::uint32_t>(expected.height)))
    throw IoError(std::string(what) + " '" + path + "' is " + size + " pixels, expected " +
                  sizeText(expected.width, expected.height) + " (the intrinsics' image size)");
  if (s.width == 0 || s.height == 0 ||
      std::uint64_t{s.width} * s.height > static_cast<std::uint64_t>(kMaxImagePixels))
    throw IoError(std::string("cannot read ") + what + " '" + path + "': its header claims " +
                  size + " pixels (at most " + std::to_string(kMaxImagePixels) +
                  " pixels are decoded)");
}

/// Decodes PNG/JPEG bytes (checked by their header first) into `out`; `path` names the source
/// in errors (a file, or "bag:topic#n" for an image inside a recording).
void decodeBytes(const uchar* data, std::size_t size, int flags, const char* what,
                 ImageSize expected, const std::string& path, cv::Mat& out) {
  if (size == 0)
    throw IoError(std::string("cannot read ") + what + " '" + path + "': it is empty (0 bytes)");
  checkHeaderSize(data, size, expected, path, what);
  // Not imdecode(bytes, flags, &out): decoding into a reused Mat leaves the previous image there
  // when it fails (OpenCV 4.6 ignores the failure), so a corrupt frame became a copy of the one
  // before it. A fresh Mat is empty on failure and measured no slower (6.2 ms per kitchen depth
  // PNG either way).
  cv::Mat decoded;
  try {
    decoded =
        cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8UC1, const_cast<uchar*>(data)), flags);
  } catch (const cv::Exception& e) {
    throw IoError(std::string("cannot read ") + what + " '" + path + "': " + e.what());
  }
  out = decoded;
  if (out.empty())
    throw IoError(std::string("cannot read ") + what + " '" + path +
                  "': corrupt or not an image OpenCV can decode");
}

/// Reads the file into `bytes` (reusing its capacity) and decodes it into `out`.
void decode(const std::string& path, int flags, const char* what, ImageSize expected,
            std::vector<uchar>& bytes, cv::Mat& out) {
  checkReadable(path, what);
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError(std::string("cannot read ") + what + " '" + path + "': cannot open");
  const auto size = static_cast<std::size_t>(in.tellg());
  in.seekg(0);
  bytes.resize(size);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw IoError(std::string("cannot read ") + what + " '" + path + "': read failed");
  decodeBytes(bytes.data(), bytes.size(), flags, what, expected, path, out);
}

void checkSize(const cv::Mat& m, ImageSize expected, const std::string& path, const char* what) {
  if ((expected.width > 0 && m.cols != expected.width) ||
      (expected.height > 0 && m.rows != expected.height))
    throw IoError(std::string(what) + " '" + path + "' is " + sizeText(m.cols, m.rows) +
                  " pixels, expected " + sizeText(expected.width, expected.height) +
                  " (the intrinsics' image size)");
}

const char* depthName(int cv_depth) {
  switch (cv_depth) {
    case CV_8U:
      return "8-bit";
    case CV_8S:
      return "8-bit signed";
    case CV_16U:
      return "16-bit";
    case CV_16S:
      return "16-bit signed";
    case CV_32F:
      return "32-bit float";
    default:
      return "non-standard";
  }
}

void writeWithOpenCv(const cv::Mat& m, const std::string& path, const char* what) {
  std::vector<uchar> bytes;
  const std::string ext = fs::path(path).extension().string();
  try {
    if (!cv::imencode(ext.empty() ? ".png" : ext, m, bytes))
      throw IoError(std::string("cannot encode ") + what + " for '" + path + "'");
  } catch (const cv::Exception& e) {
    throw IoError(std::string("cannot encode ") + what + " for '" + path + "': " + e.what());
  }
  writeFileAtomically(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace

struct ImageDecoder::Scratch {
  std::vector<uchar> bytes;
  cv::Mat color, depth;
};

ImageDecoder::ImageDecoder() : scratch_(std::make_unique<Scratch>()) {}
ImageDecoder::~ImageDecoder() = default;
ImageDecoder::ImageDecoder(ImageDecoder&&) noexcept = default;
ImageDecoder& ImageDecoder::operator=(ImageDecoder&&) noexcept = default;

ColorImage readColorImage(const std::string& path, ImageSize expected) {
  return ImageDecoder().readColor(path, expected);
}

DepthImage readDepthImage(const std::string& path, double units_per_metre, ImageSize expected) {
  return ImageDecoder().readDepth(path, units_per_metre, expected);
}

ColorImage ImageDecoder::readColor(const std::string& path, ImageSize expected) {
  decode(path, cv::IMREAD_UNCHANGED, "colour image", expected, scratch_->bytes, scratch_->color);
  return toColor(path, expected);
}

ColorImage ImageDecoder::decodeColor(const std::uint8_t* data, std::size_t size,
                                     const std::string& source, ImageSize expected) {
  decodeBytes(data, size, cv::IMREAD_UNCHANGED, "colour image", expected, source, scratch_->color);
  return toColor(source, expected);
}

ColorImage ImageDecoder::toColor(const std::string& path, ImageSize expected) {
  const cv::Mat& m = scratch_->color;
  if (m.depth() != CV_8U)
    throw IoError("colour image '" + path + "' has " + depthName(m.depth()) +
                  " channels, expected 8-bit");
  checkSize(m, expected, path, "colour image");
  if (m.channels() != 1 && m.channels() != 3 && m.channels() != 4)
    throw IoError("colour image '" + path + "' has " + std::to_string(m.channels()) +
                  " channels, expected 1, 3 or 4");
  // A plain loop rather than cv::cvtColor keeps the conversion on the calling thread (no wake-up
  // of OpenCV's thread pool for a sub-millisecond job).
  ColorImage out(m.cols, m.rows);
  const int channels = m.channels();
  for (int v = 0; v < m.rows; ++v) {
    const std::uint8_t* src = m.ptr<std::uint8_t>(v);
    std::uint8_t* dst = out.row(v);
    if (channels == 1) {
      for (int u = 0; u < m.cols; ++u) dst[3 * u] = dst[3 * u + 1] = dst[3 * u + 2] = src[u];
    } else {
      for (int u = 0; u < m.cols; ++u) {  // BGR(A) -> RGB
        dst[3 * u] = src[channels * u + 2];
        dst[3 * u + 1] = src[channels * u + 1];
        dst[3 * u + 2] = src[channels * u];
      }
    }
  }
  return out;
}

DepthImage ImageDecoder::readDepth(const std::string& path, double units_per_metre,
                                   ImageSize expected) {
  if (!(units_per_metre > 0))
    throw InputError("depth scale for '" + path + "' must be > 0 units per metre");
  decode(path, cv::IMREAD_UNCHANGED, "depth image", expected, scratch_->bytes, scratch_->depth);
  return toDepth(path, units_per_metre, expected);
}

DepthImage ImageDecoder::decodeDepth(const std::uint8_t* data, std::size_t size,
                                     double units_per_metre, const std::string& source,
                                     ImageSize expected) {
  if (!(units_per_metre > 0))
    throw InputError("depth scale for '" + source + "' must be > 0 units per metre");
  decodeBytes(data, size, cv::IMREAD_UNCHANGED, "depth image", expected, source, scratch_->depth);
  return toDepth(source, units_per_metre, expected);
}

DepthImage ImageDecoder::toDepth(const std::string& path, double units_per_metre,
                                 ImageSize expected) {
  const cv::Mat& m = scratch_->depth;
  if (m.depth() != CV_16U)
    throw IoError("depth image '" + path + "' has " + depthName(m.depth()) +
                  " pixels, expected 16-bit (raw depth units)");
  if (m.channels() != 1)
    throw IoError("depth image '" + path + "' has " + std::to_string(m.channels()) +
                  " channels, expected 1");
  checkSize(m, expected, path, "depth image");
  DepthImage out(m.cols, m.rows);
  const float scale = static_cast<float>(1.0 / units_per_metre);
  for (int v = 0; v < m.rows; ++v) {
    const std::uint16_t* src = m.ptr<std::uint16_t>(v);
    float* dst = out.row(v);
    for (int u = 0; u < m.cols; ++u) {
      const std::uint16_t raw = src[u];
      dst[u] = (raw == 0 || raw == 0xFFFF) ? 0.0f : static_cast<float>(raw) * scale;
    }
  }
  return out;
}

void writeDepthPng(const DepthImage& depth, const std::string& path, double units_per_metre) {
  cv::Mat m(depth.height(), depth.width(), CV_16UC1);
  for (int v = 0; v < depth.height(); ++v) {
    const float* src = depth.row(v);
    std::uint16_t* dst = m.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth.width(); ++u)
      dst[u] = depthToRawUnits(src[u], units_per_metre, u, v, path);
  }
  writeWithOpenCv(m, path, "depth image");
}

void writeColorImage(const ColorImage& color, const std::string& path) {
  cv::Mat bgr(color.height(), color.width(), CV_8UC3);
  for (int v = 0; v < color.height(); ++v) {
    const std::uint8_t* src = color.row(v);
    std::uint8_t* dst = bgr.ptr<std::uint8_t>(v);
    for (int u = 0; u < color.width(); ++u) {
      dst[3 * u] = src[3 * u + 2];
      dst[3 * u + 1] = src[3 * u + 1];
      dst[3 * u + 2] = src[3 * u];
    }
  }
  writeWithOpenCv(bgr, path, "colour image");
}

}  // namespace mapfuse::io
