#pragma once
// Minimal owning image types so that core does not depend on OpenCV. Row-major, tightly packed.
// io converts to and from cv::Mat without copies where possible (cv::Mat can wrap data()).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace mapfuse {

template <class T, int Channels>
class Image {
 public:
  using value_type = T;
  static constexpr int kChannels = Channels;

  Image() = default;
  Image(int width, int height, T fill = T{})
      : width_(width),
        height_(height),
        data_(static_cast<std::size_t>(width) * height * Channels, fill) {}

  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return data_.empty(); }
  std::size_t pixelCount() const { return static_cast<std::size_t>(width_) * height_; }

  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  T* row(int v) { return data_.data() + static_cast<std::size_t>(v) * width_ * Channels; }
  const T* row(int v) const {
    return data_.data() + static_cast<std::size_t>(v) * width_ * Channels;
  }
  /// Channel c of pixel (u, v): u is the column, v the row.
  T& at(int u, int v, int c = 0) { return row(v)[u * Channels + c]; }
  const T& at(int u, int v, int c = 0) const { return row(v)[u * Channels + c]; }

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<T> data_;
};

/// 8-bit colour, channels in R, G, B order.
using ColorImage = Image<std::uint8_t, 3>;
/// Depth in metres; 0 (or NaN) means no measurement.
using DepthImage = Image<float, 1>;
/// 8-bit grey.
using GrayImage = Image<std::uint8_t, 1>;

}  // namespace mapfuse
