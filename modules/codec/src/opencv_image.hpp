#pragma once
// PNG through OpenCV for the png depth and colour codecs (internal).
#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace mapfuse::codec::detail {

/// Decodes a PNG or JPEG after checking the size its header states: the expected one when given
/// (`width` > 0), else at most kMaxPixels. cv::imdecode allocates and decodes whatever a header
/// claims, so a few hundred bytes could cost minutes and gigabytes (fuzz findings
/// image/decode-bomb-128s, keyframe_codec/huge-size-17s). Errors name "keyframe <what>".
cv::Mat decodeMat(const std::uint8_t* data, std::size_t size, int flags, const char* what,
                  int width = 0, int height = 0);

/// cv::imencode as PNG at zlib level `compression`; throws InputError naming `what`.
std::vector<std::uint8_t> encodePng(const cv::Mat& m, int compression, const char* what);

}  // namespace mapfuse::codec::detail
