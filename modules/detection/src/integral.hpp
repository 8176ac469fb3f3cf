#pragma once
// Integral images and Haar feature values computed the way OpenCV's HaarEvaluator computes them
// (cascadedetect.cpp): integer rectangle sums, a float weighted sum, times the variance
// normalisation factor 1 / sqrt(A·Σx² − (Σx)²) over the window shrunk by one pixel on every side;
// windows with A·factor ≥ 0.1 (σ ≤ 10 grey levels) are skipped.
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "mapfuse/detection/cascade_trainer.hpp"

namespace mapfuse::detection {

/// A window into integral images (sum and squared sum), ready to evaluate features.
class IntegralWindow {
 public:
  IntegralWindow() = default;
  IntegralWindow(const int* sum, const std::uint32_t* sqsum, int stride, int w, int h,
                 std::shared_ptr<const std::vector<int>> owner = {})
      : sum_(sum), stride_(stride), owner_(std::move(owner)) {
    const int A = (w - 2) * (h - 2);
    const int s = rect(sum_, 1, 1, w - 2, h - 2);
    const std::uint32_t sq = rectU(sqsum, 1, 1, w - 2, h - 2);
    const double nf = static_cast<double>(A) * sq - static_cast<double>(s) * s;
    if (nf > 0) {
      inv_norm_ = static_cast<float>(1.0 / std::sqrt(nf));
      ok_ = A * inv_norm_ < 1e-1;
    }
  }

  /// Window-sized patch (CV_8UC1) with its own integral images.
  static IntegralWindow fromPatch(const cv::Mat& patch) {
    const int w = patch.cols, h = patch.rows, st = w + 1;
    auto buf = std::make_shared<std::vector<int>>(static_cast<std::size_t>(2 * st * (h + 1)), 0);
    int* s = buf->data();
    auto* q = reinterpret_cast<std::uint32_t*>(s + st * (h + 1));
    for (int y = 0; y < h; ++y) {
      int row = 0;
      std::uint32_t rowq = 0;
      const std::uint8_t* p = patch.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        row += p[x];
        rowq += static_cast<std::uint32_t>(p[x]) * p[x];
        s[(y + 1) * st + x + 1] = s[y * st + x + 1] + row;
        q[(y + 1) * st + x + 1] = q[y * st + x + 1] + rowq;
      }
    }
    return IntegralWindow(s, q, st, w, h, std::move(buf));
  }

  bool passesVarianceCheck() const { return ok_; }

  float feature(const HaarFeature& f) const {
    float v = 0.f;
    for (int r = 0; r < f.count; ++r) {
      const HaarRect& q = f.rects[static_cast<std::size_t>(r)];
      v += q.weight * static_cast<float>(rect(sum_, q.x, q.y, q.width, q.height));
    }
    return v * inv_norm_;
  }

  /// Stages passed in a row (== model.stages.size() when the window is accepted).
  int stagesPassed(const CascadeModel& m) const {
    int n = 0;
    for (const auto& st : m.stages) {
      double sum = 0;
      for (const auto& s : st.stumps)
        sum += feature(m.features[static_cast<std::size_t>(s.feature)]) < s.threshold ? s.left
                                                                                      : s.right;
      if (sum < st.threshold) return n;
      ++n;
    }
    return n;
  }
  bool passes(const CascadeModel& m) const {
    return stagesPassed(m) == static_cast<int>(m.stages.size());
  }

 private:
  int rect(const int* s, int x, int y, int w, int h) const {
    return s[y * stride_ + x] - s[y * stride_ + x + w] - s[(y + h) * stride_ + x] +
           s[(y + h) * stride_ + x + w];
  }
  std::uint32_t rectU(const std::uint32_t* s, int x, int y, int w, int h) const {
    return s[y * stride_ + x] - s[y * stride_ + x + w] - s[(y + h) * stride_ + x] +
           s[(y + h) * stride_ + x + w];
  }

  const int* sum_ = nullptr;
  int stride_ = 0;
  float inv_norm_ = 1.f;
  bool ok_ = false;
  std::shared_ptr<const std::vector<int>> owner_;
};

/// Integral images of a whole grey image (CV_8UC1).
class IntegralImage {
 public:
  explicit IntegralImage(const cv::Mat& img) : stride_(img.cols + 1) {
    const int w = img.cols, h = img.rows;
    sum_.assign(static_cast<std::size_t>(stride_) * (h + 1), 0);
    sq_.assign(sum_.size(), 0);
    for (int y = 0; y < h; ++y) {
      int row = 0;
      std::uint32_t rowq = 0;
      const std::uint8_t* p = img.ptr<std::uint8_t>(y);
      for (int x = 0; x < w; ++x) {
        row += p[x];
        rowq += static_cast<std::uint32_t>(p[x]) * p[x];  // wraps like OpenCV's 32-bit sqsum
        sum_[static_cast<std::size_t>((y + 1) * stride_ + x + 1)] =
            sum_[static_cast<std::size_t>(y * stride_ + x + 1)] + row;
        sq_[static_cast<std::size_t>((y + 1) * stride_ + x + 1)] =
            sq_[static_cast<std::size_t>(y * stride_ + x + 1)] + rowq;
      }
    }
  }
  IntegralWindow window(int x, int y, int w, int h) const {
    const std::size_t o = static_cast<std::size_t>(y * stride_ + x);
    return IntegralWindow(sum_.data() + o, sq_.data() + o, stride_, w, h);
  }

 private:
  int stride_;
  std::vector<int> sum_;
  std::vector<std::uint32_t> sq_;
};

}  // namespace mapfuse::detection
