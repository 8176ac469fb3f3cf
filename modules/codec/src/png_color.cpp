// png: lossless colour PNG through OpenCV (our images are RGB, OpenCV's codecs BGR).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "builtin_codecs.hpp"
#include "opencv_image.hpp"

namespace mapfuse::codec {
namespace {

/// RGB <-> BGR (the same swap both ways), OpenCV's vectorised conversion: a byte loop cost
/// ~0.2 ms per 640x480 image each way.
void swapRedBlue(const std::uint8_t* in, std::uint8_t* out, int width, int height) {
  const cv::Mat src(height, width, CV_8UC3, const_cast<std::uint8_t*>(in));
  cv::Mat dst(height, width, CV_8UC3, out);
  cv::cvtColor(src, dst, cv::COLOR_BGR2RGB);
}

}  // namespace

std::vector<std::uint8_t> PngColor::doEncode(const ColorImage& color) const {
  cv::Mat bgr(color.height(), color.width(), CV_8UC3);
  swapRedBlue(color.data(), bgr.ptr<std::uint8_t>(0), color.width(), color.height());
  return detail::encodePng(bgr, params_.compression, "colour");
}

ColorImage PngColor::doDecode(const std::uint8_t* data, std::size_t size) const {
  const cv::Mat bgr = detail::decodeMat(data, size, cv::IMREAD_COLOR, "colour");
  const cv::Mat packed = bgr.isContinuous() ? bgr : bgr.clone();
  ColorImage out(packed.cols, packed.rows);
  swapRedBlue(packed.ptr<std::uint8_t>(0), out.data(), packed.cols, packed.rows);
  return out;
}

}  // namespace mapfuse::codec
