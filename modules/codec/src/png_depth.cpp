// png: depth as a 16-bit single-channel PNG (OpenCV), the standard format any PNG reader
// decodes; the keyframe's depth_units_per_metre gives the scale.
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "builtin_codecs.hpp"
#include "mapfuse/core/error.hpp"
#include "opencv_image.hpp"
#include "quantize.hpp"

namespace mapfuse::codec {

std::vector<std::uint8_t> PngDepth::doEncode(const std::uint16_t* units, int width,
                                             int height) const {
  const cv::Mat m(height, width, CV_16UC1, const_cast<std::uint16_t*>(units));
  return detail::encodePng(m, params_.compression, "depth");
}

DepthImage PngDepth::doDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                              double units_per_metre) const {
  const cv::Mat m = detail::decodeMat(data, size, cv::IMREAD_UNCHANGED, "depth", width, height);
  if (m.type() != CV_16UC1) throw InputError("keyframe depth: not a 16-bit single-channel image");
  if (m.cols != width || m.rows != height)
    throw InputError("keyframe depth: " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     " image, expected " + std::to_string(width) + "x" + std::to_string(height));
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  return detail::dequantize(c.ptr<std::uint16_t>(0), width, height, units_per_metre);
}

}  // namespace mapfuse::codec
