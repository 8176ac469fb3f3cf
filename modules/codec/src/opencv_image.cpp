#include "opencv_image.hpp"

#include <string>

#include <opencv2/imgcodecs.hpp>

#include "mapfuse/codec/color_codec.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/io/image_header.hpp"

namespace mapfuse::codec::detail {

cv::Mat decodeMat(const std::uint8_t* data, std::size_t size, int flags, const char* what,
                  int width, int height) {
  if (size == 0) throw InputError(std::string("keyframe ") + what + ": no data");
  const auto s = io::detail::encodedImageSize(data, size);
  if (s.kind != io::detail::EncodedSize::kRead)
    throw InputError(std::string("keyframe ") + what + ": not a PNG or JPEG image");
  const std::string claimed = std::to_string(s.width) + "x" + std::to_string(s.height);
  if (width > 0 && (s.width != static_cast<std::uint32_t>(width) ||
                    s.height != static_cast<std::uint32_t>(height)))
    throw InputError(std::string("keyframe ") + what + ": " + claimed + " image, expected " +
                     std::to_string(width) + "x" + std::to_string(height));
  if (s.width == 0 || s.height == 0 ||
      std::uint64_t{s.width} * s.height > static_cast<std::uint64_t>(kMaxPixels))
    throw InputError(std::string("keyframe ") + what + ": bad size " + claimed);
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

std::vector<std::uint8_t> encodePng(const cv::Mat& m, int compression, const char* what) {
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".png", m, out, {cv::IMWRITE_PNG_COMPRESSION, compression}))
    throw InputError(std::string("keyframe ") + what + ": encoding failed");
  return out;
}

}  // namespace mapfuse::codec::detail
