#pragma once
// The static-table rANS coder of the depth codecs (J. Duda 2013; the 32-bit state / 16-bit word
// variant of F. Giesen's ryg_rans) and the parts of palette_rans8's model around it: symbol
// alphabet and contexts, LOCO-I's median predictor, frequency normalisation, the division-free
// encoder step, the per-thread working memory, and the stream header, palette and frequency
// tables. palette_rans8's bytes are pinned by tests: a change here that changes them needs a new
// codec name and magic.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "bytes.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::codec::detail::rans {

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

/// Working memory kept per thread across calls (a thread codes one keyframe at a time). A
/// keyframe's buffers (about 2 MB for 640x480) allocated and freed on every call cost more than the
/// coding itself where page faults are expensive: glibc returns the freed top of the heap to the
/// system, and the next call faults every page in again (a whole keyframe took 16.6 instead of 8.0
/// ms CPU in one measurement).
struct Workspace {
  std::vector<std::uint16_t> syms, words, to_rank, ranks;
  std::vector<std::uint8_t> seen;
  std::vector<std::uint32_t> counts, histograms, escapes[8], escape_row, table;
  std::vector<float> metres;
};

inline Workspace& workspace() {
  thread_local Workspace w;
  return w;
}

/// `v` with at least `n` elements (contents unspecified); keeps its memory for the next call.
template <class T>
T* sized(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

/// Writes the stream header (strips, scale bits) and the palette of the frame's distinct valid
/// values (or no palette when there are more than kMaxPalette) to `out`; returns the value ->
/// rank table (in the workspace) the strips are coded with. The mirror of readStream().
inline const std::uint16_t* writeStream(const std::uint16_t* raw, std::size_t pixels, int strips,
                                        Workspace& w, std::vector<std::uint8_t>& out) {
  std::uint8_t* const seen = sized(w.seen, 65536);
  std::fill_n(seen, 65536, std::uint8_t{0});
  for (std::size_t i = 0; i < pixels; ++i) seen[raw[i]] = 1;
  seen[0] = 0;
  std::uint32_t distinct = 0;
  for (std::uint32_t v = 0; v < 65536; ++v) distinct += seen[v];
  std::uint16_t* const to_rank = sized(w.to_rank, 65536);
  std::vector<std::uint8_t> palette;
  std::uint32_t count = kNoPalette;
  if (distinct <= kMaxPalette) {
    std::uint32_t k = 0, previous = 0;
    to_rank[0] = 0;
    for (std::uint32_t v = 1; v < 65536; ++v) {
      to_rank[v] = static_cast<std::uint16_t>(seen[v] ? ++k : 0);
      if (seen[v]) {
        putVarint(palette, v - previous);
        previous = v;
      }
    }
    count = k;
  } else {
    for (std::uint32_t v = 0; v < 65536; ++v) to_rank[v] = static_cast<std::uint16_t>(v);
  }
  out.push_back(static_cast<std::uint8_t>(strips));
  out.push_back(static_cast<std::uint8_t>(kScaleBits));
  putU32(out, count);
  putU32(out, static_cast<std::uint32_t>(palette.size()));
  out.insert(out.end(), palette.begin(), palette.end());
  return to_rank;
}

/// A depth stream's parts before the strips are decoded (pointers into the workspace).
struct DecodeInput {
  std::uint32_t strips = 1;
  std::uint32_t max_rank = 65535;        ///< largest valid rank (palette size, or 65535)
  const float* metres = nullptr;         ///< rank -> metres
  const std::uint32_t* table = nullptr;  ///< kContexts x kTotal decoding slots
  const std::uint16_t* words = nullptr;  ///< the rANS words, zero-padded past word_count
  std::size_t word_count = 0;
};

/// Reads the stream header (strips, scale bits), the palette and the frequency tables, and
/// copies the rANS words into `w` with padding for the decoders' row loop. `max_strips` is the
/// format's largest strip count (a power of two); errors name `what`.
inline DecodeInput readStream(ByteReader& in, int width, std::uint32_t max_strips,
                              double units_per_metre, Workspace& w, const char* what) {
  const auto corrupt = [what](const char* why) {
    throw InputError(std::string(what) + ": " + why);
  };
  DecodeInput d;
  d.strips = in.byte();
  if (d.strips == 0 || d.strips > max_strips || (d.strips & (d.strips - 1)) != 0 ||
      width % static_cast<int>(d.strips) != 0)
    corrupt("corrupt data (strips)");
  if (in.byte() != kScaleBits) corrupt("corrupt data (scale)");
  const std::uint32_t count = in.u32();
  const std::uint32_t palette_bytes = in.u32();
  if (palette_bytes > in.remaining()) corrupt("truncated data");
  const float scale = static_cast<float>(1.0 / units_per_metre);
  std::vector<float>& metres = w.metres;
  if (count == kNoPalette) {
    metres.resize(65536);
    for (std::uint32_t v = 0; v < 65536; ++v) metres[v] = static_cast<float>(v) * scale;
    in.sub(palette_bytes);
  } else {
    if (count > kMaxPalette) corrupt("corrupt data (palette size)");
    ByteReader pal = in.sub(palette_bytes);
    metres.resize(count + 1);
    metres[0] = 0.0f;
    std::uint32_t value = 0;
    for (std::uint32_t r = 1; r <= count; ++r) {
      value += pal.varint();
      if (value > 65535) corrupt("corrupt data (palette value)");
      metres[r] = static_cast<float>(value) * scale;
    }
    d.max_rank = count;
  }
  d.metres = metres.data();

  // Tables -> one lookup entry per slot: symbol | (frequency - 1) << 8 | (slot - start) << 19 |
  // symbolClass(symbol) << 30. A context without symbols maps every slot to "invalid" and leaves
  // the state as it is (only corrupt data reaches it; the final-state check then fails).
  std::uint32_t* const table = sized(w.table, kContexts * kTotal);
  for (int c = 0; c < kContexts; ++c) {
    std::uint32_t* t = table + static_cast<std::size_t>(c) * kTotal;
    const std::uint32_t used = in.varint();
    if (used > 256) corrupt("corrupt data (table)");
    if (used == 0) {
      for (std::uint32_t slot = 0; slot < kTotal; ++slot)
        t[slot] = kInvalid | (kTotal - 1) << 8 | slot << 19 | 2u << 30;
      continue;
    }
    std::uint32_t start = 0, sym = 0;
    for (std::uint32_t k = 0; k < used; ++k) {
      sym += in.byte() + (k == 0 ? 0 : 1);
      const std::uint32_t f = in.varint();
      if (sym > 255 || f == 0 || f > kTotal - start) corrupt("corrupt data (table)");
      const std::uint32_t fixed = sym | (f - 1) << 8 | symbolClass(sym) << 30;
      for (std::uint32_t j = 0; j < f; ++j) t[start + j] = fixed | j << 19;
      start += f;
    }
    if (start != kTotal) corrupt("corrupt data (table sum)");
  }
  d.table = table;

  const std::size_t stream_bytes = in.remaining();
  if (stream_bytes % 2 != 0 || stream_bytes < 4 * d.strips) corrupt("truncated data (stream)");
  d.word_count = stream_bytes / 2;
  // Padding: more than one row can consume (each symbol takes at most one word, a pixel at most
  // four symbols).
  const std::size_t padding = 4 * static_cast<std::size_t>(width) + 16;
  std::uint16_t* const words = sized(w.words, d.word_count + padding);
  const std::uint8_t* s = in.position();
  for (std::size_t k = 0; k < d.word_count; ++k)
    words[k] = static_cast<std::uint16_t>(s[2 * k] | s[2 * k + 1] << 8);
  std::fill_n(words + d.word_count, padding, std::uint16_t{0});
  d.words = words;
  return d;
}

}  // namespace mapfuse::codec::detail::rans
