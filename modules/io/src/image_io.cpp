#include "mapfuse/io/image_io.hpp"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::io {
namespace {

namespace fs = std::filesystem;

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

/// Reads the file into `bytes` (reusing its capacity) and decodes it into `out`.
void decode(const std::string& path, int flags, const char* what, std::vector<uchar>& bytes,
            cv::Mat& out) {
  checkReadable(path, what);
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw IoError(std::string("cannot read ") + what + " '" + path + "': cannot open");
  const auto size = static_cast<std::size_t>(in.tellg());
  in.seekg(0);
  bytes.resize(size);
  if (!in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size)))
    throw IoError(std::string("cannot read ") + what + " '" + path + "': read failed");
  // Not imdecode(bytes, flags, &out): decoding into a reused Mat leaves the previous image there
  // when it fails (OpenCV 4.6 ignores the failure), so a corrupt frame became a copy of the one
  // before it. A fresh Mat is empty on failure and measured no slower (6.2 ms per kitchen depth
  // PNG either way).
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(bytes, flags);
  } catch (const cv::Exception& e) {
    throw IoError(std::string("cannot read ") + what + " '" + path + "': " + e.what());
  }
  out = decoded;
  if (out.empty())
    throw IoError(std::string("cannot read ") + what + " '" + path +
                  "': corrupt or not an image OpenCV can decode");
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
  decode(path, cv::IMREAD_UNCHANGED, "colour image", scratch_->bytes, scratch_->color);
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
  decode(path, cv::IMREAD_UNCHANGED, "depth image", scratch_->bytes, scratch_->depth);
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
    for (int u = 0; u < depth.width(); ++u) {
      const double raw =
          std::isfinite(src[u]) && src[u] > 0 ? std::round(src[u] * units_per_metre) : 0.0;
      if (raw >= 65535.0)
        throw InputError("depth " + std::to_string(src[u]) + " m at pixel (" + std::to_string(u) +
                         ", " + std::to_string(v) + ") does not fit a 16-bit PNG for '" + path +
                         "'");
      dst[u] = static_cast<std::uint16_t>(raw);
    }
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
