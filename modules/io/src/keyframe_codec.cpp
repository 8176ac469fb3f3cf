#include "mapfuse/io/keyframe_codec.hpp"

#include <cmath>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "mapfuse/core/error.hpp"

namespace mapfuse::io {
namespace {

constexpr std::size_t kHeaderBytes = 160;  // ids, stamps, intrinsics, pose, codec names

cv::Mat decodeMat(const std::uint8_t* data, std::size_t size, int flags, const char* what) {
  if (size == 0) throw InputError(std::string("keyframe ") + what + ": no data");
  cv::Mat m;
  try {
    m = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data)),
                     flags);
  } catch (const cv::Exception& e) {
    throw InputError(std::string("keyframe ") + what + ": corrupt data (" + e.what() + ")");
  }
  if (m.empty()) throw InputError(std::string("keyframe ") + what + ": corrupt or truncated data");
  return m;
}

std::vector<std::uint8_t> encodeMat(const cv::Mat& m, const std::string& ext,
                                    const std::vector<int>& params, const char* what) {
  std::vector<std::uint8_t> out;
  if (!cv::imencode(ext, m, out, params))
    throw InputError(std::string("keyframe ") + what + ": encoding failed");
  return out;
}

}  // namespace

std::size_t EncodedKeyframe::bytes() const {
  return kHeaderBytes + depth.size() + color.size();
}

std::string KeyframeCodecOptions::validate() const {
  bool known = false;
  for (const auto& c : depthCodecs()) known = known || c == depth_codec;
  if (!known) return "unknown depth codec '" + depth_codec + "'";
  if (color_codec != "jpeg" && color_codec != "png" && color_codec != "none")
    return "unknown colour codec '" + color_codec + "' (jpeg, png, none)";
  if (jpeg_quality < 1 || jpeg_quality > 100) return "jpeg_quality must be in 1..100";
  if (!(depth_units_per_metre > 0.0) || !std::isfinite(depth_units_per_metre))
    return "depth_units_per_metre must be positive";
  return "";
}

std::vector<std::string> depthCodecs() {
  return {"png"};
}

std::vector<std::uint8_t> encodeDepth(const DepthImage& depth, const std::string& codec,
                                      double units_per_metre) {
  if (codec != "png") throw InputError("unknown depth codec '" + codec + "'");
  cv::Mat raw(depth.height(), depth.width(), CV_16UC1);
  for (int v = 0; v < depth.height(); ++v) {
    const float* in = depth.row(v);
    auto* out = raw.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth.width(); ++u) {
      const float z = in[u];
      if (!(z > 0.0f) || !std::isfinite(z)) {
        out[u] = 0;
        continue;
      }
      const double r = std::round(z * units_per_metre);
      if (r > 65535.0)
        throw InputError("keyframe depth " + std::to_string(z) + " m does not fit 16 bits at " +
                         std::to_string(units_per_metre) + " units per metre");
      out[u] = static_cast<std::uint16_t>(r);
    }
  }
  return encodeMat(raw, ".png", {cv::IMWRITE_PNG_COMPRESSION, 1}, "depth");
}

DepthImage decodeDepth(const std::uint8_t* data, std::size_t size, const std::string& codec,
                       int width, int height, double units_per_metre) {
  if (codec != "png") throw InputError("unknown depth codec '" + codec + "'");
  const cv::Mat m = decodeMat(data, size, cv::IMREAD_UNCHANGED, "depth");
  if (m.type() != CV_16UC1) throw InputError("keyframe depth: not a 16-bit single-channel image");
  if (m.cols != width || m.rows != height)
    throw InputError("keyframe depth: " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     " image, expected " + std::to_string(width) + "x" + std::to_string(height));
  DepthImage out(width, height);
  const float scale = static_cast<float>(1.0 / units_per_metre);
  for (int v = 0; v < height; ++v) {
    const auto* in = m.ptr<std::uint16_t>(v);
    float* o = out.row(v);
    for (int u = 0; u < width; ++u) o[u] = static_cast<float>(in[u]) * scale;
  }
  return out;
}

EncodedKeyframe encodeKeyframe(const Keyframe& keyframe, const KeyframeCodecOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw InputError("keyframe codec: " + why);
  const Frame& f = keyframe.frame;
  EncodedKeyframe e;
  e.robot_id = keyframe.robot_id;
  e.index = keyframe.index;
  e.sequence = f.sequence;
  e.timestamp_s = f.timestamp_s;
  e.intrinsics = f.intrinsics;
  e.color_intrinsics = f.color_intrinsics;
  e.T_world_camera_gt = f.T_world_camera_gt;
  e.depth_codec = options.depth_codec;
  e.depth_units_per_metre = options.depth_units_per_metre;
  e.depth_width = f.depth.width();
  e.depth_height = f.depth.height();
  if (!f.depth.empty())
    e.depth = encodeDepth(f.depth, options.depth_codec, options.depth_units_per_metre);
  if (!f.color.empty() && options.color_codec != "none") {
    cv::Mat bgr(f.color.height(), f.color.width(), CV_8UC3);
    for (int v = 0; v < f.color.height(); ++v) {
      const std::uint8_t* in = f.color.row(v);
      auto* out = bgr.ptr<std::uint8_t>(v);
      for (int u = 0; u < f.color.width(); ++u) {
        out[3 * u + 0] = in[3 * u + 2];
        out[3 * u + 1] = in[3 * u + 1];
        out[3 * u + 2] = in[3 * u + 0];
      }
    }
    e.color_codec = options.color_codec;
    e.color =
        options.color_codec == "jpeg"
            ? encodeMat(bgr, ".jpg", {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality}, "colour")
            : encodeMat(bgr, ".png", {cv::IMWRITE_PNG_COMPRESSION, 1}, "colour");
  }
  return e;
}

Keyframe decodeKeyframe(const EncodedKeyframe& e) {
  if (const std::string why = e.intrinsics.validate(); !why.empty())
    throw InputError("keyframe r" + std::to_string(e.robot_id) + ":" + std::to_string(e.index) +
                     ": " + why);
  if (!(e.depth_units_per_metre > 0.0))
    throw InputError("keyframe: depth_units_per_metre must be positive");
  Keyframe kf;
  kf.robot_id = e.robot_id;
  kf.index = e.index;
  Frame& f = kf.frame;
  f.robot_id = e.robot_id;
  f.sequence = e.sequence;
  f.timestamp_s = e.timestamp_s;
  f.intrinsics = e.intrinsics;
  f.color_intrinsics = e.color_intrinsics;
  f.T_world_camera_gt = e.T_world_camera_gt;
  f.source = "keyframe r" + std::to_string(e.robot_id) + ":" + std::to_string(e.index);
  if (!e.depth.empty()) {
    if (e.depth_width != e.intrinsics.width || e.depth_height != e.intrinsics.height)
      throw InputError(f.source + ": depth size disagrees with the intrinsics");
    f.depth = decodeDepth(e.depth.data(), e.depth.size(), e.depth_codec, e.depth_width,
                          e.depth_height, e.depth_units_per_metre);
  }
  if (!e.color.empty()) {
    if (e.color_codec != "jpeg" && e.color_codec != "png")
      throw InputError(f.source + ": unknown colour codec '" + e.color_codec + "'");
    const cv::Mat bgr = decodeMat(e.color.data(), e.color.size(), cv::IMREAD_COLOR, "colour");
    f.color = ColorImage(bgr.cols, bgr.rows);
    for (int v = 0; v < bgr.rows; ++v) {
      const auto* in = bgr.ptr<std::uint8_t>(v);
      std::uint8_t* out = f.color.row(v);
      for (int u = 0; u < bgr.cols; ++u) {
        out[3 * u + 0] = in[3 * u + 2];
        out[3 * u + 1] = in[3 * u + 1];
        out[3 * u + 2] = in[3 * u + 0];
      }
    }
  }
  return kf;
}

}  // namespace mapfuse::io
