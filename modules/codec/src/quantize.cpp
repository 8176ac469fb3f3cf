// Metres <-> 16-bit depth units, the lossless quantisation every depth codec codes.
#include "quantize.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "mapfuse/core/error.hpp"

namespace mapfuse::codec::detail {

/// Metres → 16-bit units in `raw` (resized); invalid depth → 0.
void quantize(const DepthImage& depth, double units_per_metre, std::vector<std::uint16_t>& raw) {
  raw.resize(depth.pixelCount());
  const float* in = depth.data();
  // A value out of range is looked for afterwards. NaN and infinities compare false, so they
  // become 0 like other invalid depth.
  bool too_far = false;
  std::size_t i = 0;
#ifdef __SSE2__
  // Eight pixels at a time, the same double arithmetic as the scalar loop below (which does the
  // tail; the compilers left it scalar and branchy: ~0.4 ms of a 640x480 frame).
  {
    const __m128d units = _mm_set1_pd(units_per_metre);
    const __m128d half = _mm_set1_pd(0.5);
    const __m128d zero = _mm_setzero_pd();
    const __m128d inf = _mm_set1_pd(std::numeric_limits<double>::infinity());
    const __m128d top = _mm_set1_pd(65535.0);
    const __m128d limit = _mm_set1_pd(65536.0);
    const __m128i offset = _mm_set1_epi32(32768);
    __m128d far = _mm_setzero_pd();
    // Two doubles → two int32 in the low half.
    const auto convert = [&](__m128 four, bool high) {
      const __m128d d = _mm_cvtps_pd(high ? _mm_movehl_ps(four, four) : four);
      const __m128d valid = _mm_and_pd(_mm_cmpgt_pd(d, zero), _mm_cmplt_pd(d, inf));
      const __m128d r = _mm_and_pd(valid, _mm_add_pd(_mm_mul_pd(d, units), half));
      far = _mm_or_pd(far, _mm_cmpge_pd(r, limit));
      return _mm_cvttpd_epi32(_mm_min_pd(r, top));
    };
    const auto four = [&](const float* q) {
      const __m128 f = _mm_loadu_ps(q);
      return _mm_sub_epi32(_mm_unpacklo_epi64(convert(f, false), convert(f, true)), offset);
    };
    std::uint16_t* out = raw.data();
    for (; i + 8 <= raw.size(); i += 8) {
      const __m128i packed = _mm_packs_epi32(four(in + i), four(in + i + 4));  // biased by 2^15
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i),
                       _mm_xor_si128(packed, _mm_set1_epi16(static_cast<short>(0x8000))));
    }
    too_far = _mm_movemask_pd(far) != 0;
  }
#endif
  for (; i < raw.size(); ++i) {
    const float z = in[i];
    const bool valid = z > 0.0f && z < std::numeric_limits<float>::infinity();
    const double r = valid ? static_cast<double>(z) * units_per_metre + 0.5 : 0.0;  // round
    too_far |= r >= 65536.0;
    raw[i] = static_cast<std::uint16_t>(std::min(r, 65535.0));  // truncation of r + 0.5
  }
  if (too_far)
    for (std::size_t i = 0; i < raw.size(); ++i)
      if (in[i] > 0.0f && std::isfinite(in[i]) &&
          static_cast<double>(in[i]) * units_per_metre + 0.5 >= 65536.0)
        throw InputError("keyframe depth " + std::to_string(in[i]) + " m does not fit 16 bits at " +
                         std::to_string(units_per_metre) + " units per metre");
}

DepthImage dequantize(const std::uint16_t* raw, int width, int height, double units_per_metre) {
  DepthImage out(width, height);
  const float scale = static_cast<float>(1.0 / units_per_metre);
  float* o = out.data();
  for (std::size_t i = 0; i < out.pixelCount(); ++i) o[i] = static_cast<float>(raw[i]) * scale;
  return out;
}

}  // namespace mapfuse::codec::detail
