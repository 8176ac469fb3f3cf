#pragma once
// The model and rANS primitives palette_rans4 and palette_rans8 share (keyframe_codec_rans4.cpp,
// keyframe_codec_rans8.cpp): symbol alphabet and contexts, LOCO-I's median predictor, frequency
// normalisation and Giesen's division-free rANS encoder step. Both formats are pinned by tests, so
// a change here changes two formats' bytes: give it a new codec name instead.
#include <algorithm>
#include <cstdint>

namespace mapfuse::io::detail::rans_model {

constexpr std::uint32_t kMaxPalette = 4096;
constexpr std::uint32_t kNoPalette = 0xffffffffu;
constexpr std::uint32_t kScaleBits = 11;
constexpr std::uint32_t kTotal = 1u << kScaleBits;
constexpr std::uint32_t kStateLow = 1u << 15;  // states live in [2^15, 2^31)

constexpr int kRowContexts = 15;
constexpr int kClasses = 3;
constexpr int kEscapeContext = kRowContexts * kClasses;  // three: bytes 0, 1, 2
constexpr int kContexts = kEscapeContext + 3;
constexpr std::uint32_t kEscape = 254;
constexpr std::uint32_t kInvalid = 255;

/// LOCO-I's median edge detector: a + b − c clamped to [min(a, b), max(a, b)].
inline std::int32_t median(std::int32_t a, std::int32_t b, std::int32_t c) {
  return std::min(std::max(a + b - c, std::min(a, b)), std::max(a, b));
}

/// Class of a symbol for the next pixel's context: 0 zero residual, 1 non-zero, 2 invalid.
inline std::uint32_t symbolClass(std::uint32_t sym) {
  return static_cast<std::uint32_t>(sym != 0) + static_cast<std::uint32_t>(sym == kInvalid);
}

/// Counts → frequencies summing to kTotal, every seen symbol at least 1; the most frequent
/// symbol absorbs the rounding (or, when many are forced to 1, the others give in turn).
inline void normalize(const std::uint32_t* count, std::uint32_t* freq) {
  std::uint64_t total = 0;
  for (int s = 0; s < 256; ++s) total += count[s];
  std::fill_n(freq, 256, 0u);
  if (total == 0) return;
  std::uint32_t sum = 0;
  int largest = 0;
  for (int s = 0; s < 256; ++s) {
    if (count[s] == 0) continue;
    freq[s] = static_cast<std::uint32_t>(std::max<std::uint64_t>(1, count[s] * kTotal / total));
    sum += freq[s];
    if (count[s] > count[largest]) largest = s;
  }
  while (sum != kTotal) {
    if (sum < kTotal) {
      freq[largest] += kTotal - sum;
      sum = kTotal;
    } else {
      for (int s = 0; s < 256 && sum > kTotal; ++s)
        if (freq[s] > 1) {
          const std::uint32_t take = std::min(freq[s] - 1, sum - kTotal);
          freq[s] -= take;
          sum -= take;
        }
    }
  }
}

/// Division-free rANS encoding (Giesen's rans_byte): x / f as a multiply by a rounded reciprocal
/// and a shift, exact for x < 2^31.
struct EncSymbol {
  std::uint32_t x_max = 0, rcp_freq = 0, bias = 0, cmpl_freq = 0, rcp_shift = 0;
};

inline EncSymbol encSymbol(std::uint32_t start, std::uint32_t f) {
  EncSymbol e;
  e.x_max = ((kStateLow >> kScaleBits) << 16) * f;
  e.cmpl_freq = kTotal - f;
  if (f < 2) {
    e.rcp_freq = ~0u;
    e.rcp_shift = 0;
    e.bias = start + kTotal - 1;
  } else {
    std::uint32_t shift = 0;
    while (f > (1u << shift)) ++shift;
    e.rcp_freq = static_cast<std::uint32_t>(((1ull << (shift + 31)) + f - 1) / f);
    e.rcp_shift = shift - 1;
    e.bias = start;
  }
  e.rcp_shift += 32;
  return e;
}

inline void ransPut(std::uint32_t& x, std::uint16_t*& p, const EncSymbol& e) {
  if (x >= e.x_max) {
    *--p = static_cast<std::uint16_t>(x);
    x >>= 16;
  }
  const auto q =
      static_cast<std::uint32_t>((static_cast<std::uint64_t>(x) * e.rcp_freq) >> e.rcp_shift);
  x += e.bias + q * e.cmpl_freq;
}

}  // namespace mapfuse::io::detail::rans_model
