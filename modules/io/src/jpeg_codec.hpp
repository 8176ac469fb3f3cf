#pragma once
// Colour JPEG of the keyframe codec through libjpeg(-turbo) directly (internal to io): RGB in and
// out without OpenCV's BGR conversions and intermediate cv::Mat (0.6 of 2.2 ms per 640x480
// keyframe). The files are standard baseline JPEG (4:2:0, standard Huffman tables), byte for
// byte what cv::imencode wrote at the same quality, and decode to the same pixels.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "mapfuse/core/image.hpp"

namespace mapfuse::io::detail {

/// Encodes `rgb` (width × height × 3, R G B) as a baseline JPEG of `quality` 1..100.
/// Throws InputError when libjpeg fails.
std::vector<std::uint8_t> encodeJpegRgb(const std::uint8_t* rgb, int width, int height,
                                        int quality);

/// Decodes a JPEG into an RGB image. Throws InputError naming `what` for a corrupt or truncated
/// stream (libjpeg's warnings included) or a size of 0 or more than `max_pixels` (checked from
/// the header, before the image is allocated).
ColorImage decodeJpegRgb(const std::uint8_t* data, std::size_t size, long long max_pixels,
                         const char* what);

}  // namespace mapfuse::io::detail
