// palette_rans8, the default depth codec: palette ranks, LOCO-I's median predictor, a row-context
// model and static rANS tables (rans.hpp), with the pixels of N = 8 strips laid out as the eight
// 16-bit lanes of an SSE2 register.
//
// Structured-light depth takes few distinct values per frame (the sensor quantises disparity);
// each value is replaced by its rank among them, so neighbouring differences are tiny at every
// range, and the median predictor leaves residuals that are mostly 0. The image is cut into eight
// vertical strips and every row is kept in lane order (pixel u of strips 0..7 adjacent), so that
// the predictor, the symbols and the contexts of pixel u of all eight strips are one SSE2 vector
// operation each (x86-64's baseline; no CPU dispatch needed), and the rANS pass runs eight
// independent states. Each strip is its own image for the neighbours: at a strip's first column
// the left and up-left pixels are the upper one, at its last column the up-right pixel is the
// upper one. (Measured against the formats it replaced: docs/formats.md.)
//
// Container: "MFN8", u16 divisor (always 1), u32 pixel count (little endian), then the body:
//   u8 strips N (8 when the width is a multiple of 8 and ≥ 64, else 4 when a multiple of 4 and
//       ≥ 32, 2 when even and ≥ 16, else 1),
//   u8 scale bits (11)
//   u32 palette count (0xffffffff: no palette, ranks are the values), u32 palette bytes, the
//       palette as ascending delta varints
//   per context (kContexts = 48): varint used symbols, then (u8 symbol − previous symbol − 1,
//       varint frequency) pairs, frequencies summing to 2^scale
//   the word stream (u16 little endian): N initial states (u32 as two words, low first), then
//       the renormalisation words in decoding order (rows, columns u, strips 0..N−1).
// Pixel model, on filled ranks F (an invalid pixel's F is its left neighbour's, 0 above the
// image), within a strip: a = left (the upper one at the strip's first column), b = up,
// c = up-left (b at the first column), d = up-right (b at the last column). Prediction:
// a + b − c clamped to [min(a, b), max(a, b)]. Row context: 0 when the upper pixel is invalid,
// else 1 + 2 × bucket of |b−c| + |b−d| (0, 1, 2, ≤4, ≤8, ≤16, more) + "upper residual
// non-zero"; context = 3 × row context + class of the strip's previous symbol (0 zero
// residual, 1 non-zero, 2 invalid or the strip's first column). Symbol: zig-zagged residual
// 0..253, 254 = escape (three more symbols in the escape contexts give z − 254, low byte
// first), 255 = invalid pixel.
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <utility>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "builtin_codecs.hpp"
#include "bytes.hpp"
#include "legacy_formats.hpp"
#include "mapfuse/core/error.hpp"
#include "rans.hpp"

namespace mapfuse::codec {
namespace {

using namespace detail::rans;  // NOLINT: the coder and its tables, rans.hpp
using detail::ByteReader;
using detail::putU32;
using detail::putVarint;
using detail::unzigzag;
using detail::zigzag;

const char* const kWhat = "keyframe depth (palette_rans8)";

[[noreturn]] void corrupt(const std::string& why) {
  throw InputError(std::string(kWhat) + ": " + why);
}

int stripsFor(int width) {
  if (width % 8 == 0 && width >= 64) return 8;
  if (width % 4 == 0 && width >= 32) return 4;
  if (width % 2 == 0 && width >= 16) return 2;
  return 1;
}

#if defined(__GNUC__)
#define MAPFUSE_RANS8_INLINE inline __attribute__((always_inline))
#else
#define MAPFUSE_RANS8_INLINE inline
#endif

/// Row context × kClasses of one pixel from the row above: b up, l up-left, r up-right, sym the
/// upper pixel's symbol.
inline std::uint8_t contextOf(std::int32_t b, std::int32_t l, std::int32_t r, std::uint32_t sym) {
  const std::int32_t t = std::abs(b - l) + std::abs(b - r);
  // Activity bucket: 0, 1, 2, ≤4, ≤8, ≤16, more.
  const std::int32_t bucket = (t > 0) + (t > 1) + (t > 2) + (t > 4) + (t > 8) + (t > 16);
  const std::int32_t row_ctx = sym == kInvalid ? 0 : 1 + bucket * 2 + (sym != 0);
  return static_cast<std::uint8_t>(row_ctx * kClasses);
}

/// Row contexts × kClasses of `count` lane-ordered pixels from the previous row's filled ranks
/// `f` (left neighbour at −N, right at +N, border columns included) and symbols. SSE2 (x86-64's
/// baseline) eight pixels at a time with saturating 16-bit arithmetic.
template <int N>
void contextsOf(const std::uint16_t* f, const std::uint8_t* symbols, std::uint8_t* ctx, int count) {
  int i = 0;
#ifdef __SSE2__
  const __m128i zero = _mm_setzero_si128();
  const __m128i k17 = _mm_set1_epi16(17);
  const __m128i invalid = _mm_set1_epi16(static_cast<short>(kInvalid));
  const auto greater = [](__m128i t, short k) { return _mm_cmpgt_epi16(t, _mm_set1_epi16(k)); };
  for (; i + 8 <= count; i += 8) {
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(f + i));
    const __m128i l = _mm_loadu_si128(reinterpret_cast<const __m128i*>(f + i - N));
    const __m128i r = _mm_loadu_si128(reinterpret_cast<const __m128i*>(f + i + N));
    const __m128i dl = _mm_or_si128(_mm_subs_epu16(b, l), _mm_subs_epu16(l, b));
    const __m128i dr = _mm_or_si128(_mm_subs_epu16(b, r), _mm_subs_epu16(r, b));
    __m128i t = _mm_adds_epu16(dl, dr);
    t = _mm_subs_epu16(t, _mm_subs_epu16(t, k17));  // min(t, 17): now a small signed value
    const __m128i minus_bucket =
        _mm_add_epi16(_mm_add_epi16(_mm_add_epi16(greater(t, 0), greater(t, 1)),
                                    _mm_add_epi16(greater(t, 2), greater(t, 4))),
                      _mm_add_epi16(greater(t, 8), greater(t, 16)));
    const __m128i s =
        _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(symbols + i)), zero);
    __m128i row_ctx =
        _mm_add_epi16(_mm_sub_epi16(_mm_set1_epi16(2), _mm_add_epi16(minus_bucket, minus_bucket)),
                      _mm_cmpeq_epi16(s, zero));
    row_ctx = _mm_andnot_si128(_mm_cmpeq_epi16(s, invalid), row_ctx);
    const __m128i scaled = _mm_add_epi16(row_ctx, _mm_add_epi16(row_ctx, row_ctx));  // × 3
    _mm_storel_epi64(reinterpret_cast<__m128i*>(ctx + i), _mm_packus_epi16(scaled, zero));
  }
#endif
  for (; i < count; ++i) ctx[i] = contextOf(f[i], f[i - N], f[i + N], symbols[i]);
}

/// The rows the model looks at, in lane order ((u + 1) × N + s for column u of strip s, so that
/// the N strips' pixels u are adjacent): filled ranks of the previous and the current row with a
/// border column each side (u = −1 and u = sw repeat the strip's first and last column), the
/// previous row's symbols and the current row's contexts.
template <int N>
class LaneRows {
 public:
  explicit LaneRows(int sw)
      : sw_(sw),
        stride_(static_cast<std::size_t>(sw + 2) * N),
        filled_(2 * stride_, 0),
        symbols_(2 * static_cast<std::size_t>(sw) * N, std::uint8_t{kInvalid}),
        contexts_(static_cast<std::size_t>(sw) * N) {}
  std::uint16_t* previousFilled() { return filled_.data() + N + (flip_ ? stride_ : 0); }
  std::uint16_t* currentFilled() { return filled_.data() + N + (flip_ ? 0 : stride_); }
  std::uint8_t* previousSymbols() { return symbols_.data() + (flip_ ? pixels() : 0); }
  std::uint8_t* currentSymbols() { return symbols_.data() + (flip_ ? 0 : pixels()); }
  const std::uint8_t* contexts() const { return contexts_.data(); }

  /// Border columns of the previous row, then the current row's contexts from it.
  void computeContexts() {
    std::uint16_t* f = previousFilled();
    for (int s = 0; s < N; ++s) {
      f[s - N] = f[s];
      f[static_cast<std::size_t>(sw_) * N + s] = f[static_cast<std::size_t>(sw_ - 1) * N + s];
    }
    contextsOf<N>(f, previousSymbols(), contexts_.data(), sw_ * N);
  }
  void next() { flip_ = !flip_; }

 private:
  std::size_t pixels() const { return static_cast<std::size_t>(sw_) * N; }
  int sw_;
  std::size_t stride_;
  std::vector<std::uint16_t> filled_;
  std::vector<std::uint8_t> symbols_;
  std::vector<std::uint8_t> contexts_;
  bool flip_ = false;
};

/// Pixel u of every strip for the encoder's backward pass (one pixel's symbol, after its escape
/// bytes in reverse).
MAPFUSE_RANS8_INLINE void encodePixel(std::uint32_t& x, std::vector<std::uint32_t>& escapes,
                                      std::size_t& escape_at, std::uint16_t k, const EncSymbol* e,
                                      std::uint16_t*& p) {
  if ((k & 0xffu) == kEscape) {
    const std::uint32_t z = escapes[--escape_at];
    ransPut(x, p, e[(kEscapeContext + 2) * 256u + (z >> 16)]);
    ransPut(x, p, e[(kEscapeContext + 1) * 256u + ((z >> 8) & 0xffu)]);
    ransPut(x, p, e[kEscapeContext * 256u + (z & 0xffu)]);
  }
  ransPut(x, p, e[k]);
}

template <std::size_t... I>
struct StripIndices {};
template <int N, std::size_t... I>
struct ReverseHelper {
  using type = typename ReverseHelper<N - 1, I..., static_cast<std::size_t>(N - 1)>::type;
};
template <std::size_t... I>
struct ReverseHelper<0, I...> {
  using type = StripIndices<I...>;
};
/// N − 1, …, 0.
template <int N>
using ReverseIndex = typename ReverseHelper<N>::type;

/// Strips N − 1, …, 0 of one lane-ordered column (a fold, so that the states stay in registers).
template <std::size_t... I>
MAPFUSE_RANS8_INLINE void encodeColumn(std::uint32_t* x, std::vector<std::uint32_t>* escapes,
                                       std::size_t* escape_at, const std::uint16_t* column,
                                       const EncSymbol* e, std::uint16_t*& p, StripIndices<I...>) {
  (encodePixel(x[I], escapes[I], escape_at[I], column[I], e, p), ...);
}

#ifdef __SSE2__
constexpr short kBias = static_cast<short>(0x8000);  // u16 ↔ i16 order (x ^ 0x8000)

/// min(max(mn, c), mx) etc. on biased ranks: the median predictor of eight lanes as
/// mn + mx − clamp(c, mn, mx), exact modulo 2^16 (the result lies in [mn, mx]).
inline __m128i predict8(__m128i a, __m128i b, __m128i c) {
  const __m128i mn = _mm_min_epi16(a, b);
  const __m128i mx = _mm_max_epi16(a, b);
  const __m128i cl = _mm_max_epi16(mn, _mm_min_epi16(mx, c));
  return _mm_add_epi16(mn, _mm_sub_epi16(mx, cl));
}

inline __m128i select8(__m128i mask, __m128i if_true, __m128i if_false) {
  return _mm_or_si128(_mm_and_si128(mask, if_true), _mm_andnot_si128(mask, if_false));
}
#endif

/// Encoder pass 1 for one row of N = 8 lanes: symbols, contexts and filled ranks from the
/// lane-ordered ranks `r`. Returns false when it did nothing (no SSE2).
template <int N>
bool encodeRow8(const std::uint16_t* r, const std::uint16_t* prev, const std::uint8_t* ctx,
                std::uint16_t* cur, std::uint8_t* sym_row, std::uint16_t* srow, int sw,
                std::vector<std::uint32_t>* escapes) {
#if defined(__SSE2__) && !defined(MAPFUSE_RANS8_SCALAR)  // the scalar path: a check of the format
  if constexpr (N == 8) {
    const __m128i bias = _mm_set1_epi16(kBias);
    const __m128i zero = _mm_setzero_si128();
    const __m128i one = _mm_set1_epi16(1);
    const __m128i k253 = _mm_set1_epi16(253);
    const __m128i k254 = _mm_set1_epi16(254);
    const __m128i k255 = _mm_set1_epi16(255);
    const auto load = [](const std::uint16_t* q) {
      return _mm_loadu_si128(reinterpret_cast<const __m128i*>(q));
    };
    __m128i a = _mm_xor_si128(load(prev), bias);
    __m128i cls = _mm_set1_epi16(2);
    for (int u = 0; u < sw; ++u) {
      const int i = u * 8;
      const __m128i b = _mm_xor_si128(load(prev + i), bias);
      const __m128i c = _mm_xor_si128(load(prev + i - 8), bias);
      const __m128i rank = load(r + i);
      const __m128i rb = _mm_xor_si128(rank, bias);
      const __m128i pred = predict8(a, b, c);
      const __m128i d = _mm_subs_epi16(rb, pred);  // the residual, saturated to 16 bits
      const __m128i z = _mm_xor_si128(_mm_slli_epi16(d, 1), _mm_srai_epi16(d, 15));
      const __m128i inv = _mm_cmpeq_epi16(rank, zero);
      // z ≥ 254 (an escape; exact: a saturated residual is far beyond).
      const __m128i esc = _mm_andnot_si128(
          inv, _mm_andnot_si128(_mm_cmpeq_epi16(_mm_subs_epu16(z, k253), zero), k255));
      if (_mm_movemask_epi8(esc) != 0) {
        alignas(16) std::uint16_t pv[8];
        _mm_store_si128(reinterpret_cast<__m128i*>(pv), _mm_xor_si128(pred, bias));
        for (int s = 0; s < 8; ++s) {
          const std::uint32_t rs = r[i + s];
          if (rs == 0) continue;
          const std::uint32_t zz =
              zigzag(static_cast<std::int32_t>(rs) - static_cast<std::int32_t>(pv[s]));
          if (zz >= kEscape) escapes[s].push_back(zz - kEscape);
        }
      }
      const __m128i sym = select8(inv, k255, _mm_sub_epi16(z, _mm_subs_epu16(z, k254)));
      a = select8(inv, a, rb);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(cur + i), _mm_xor_si128(a, bias));
      _mm_storel_epi64(reinterpret_cast<__m128i*>(sym_row + i), _mm_packus_epi16(sym, zero));
      const __m128i ctx16 =
          _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(ctx + i)), zero);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(srow + i),
                       _mm_or_si128(_mm_slli_epi16(_mm_add_epi16(ctx16, cls), 8), sym));
      cls = _mm_add_epi16(_mm_andnot_si128(_mm_cmpeq_epi16(sym, zero), one),
                          _mm_and_si128(_mm_cmpeq_epi16(sym, k255), one));
    }
    return true;
  }
#endif
  (void)r, (void)prev, (void)ctx, (void)cur, (void)sym_row, (void)srow, (void)sw, (void)escapes;
  return false;
}

/// Encoder pass 1 for one row of N lanes without SSE2 (or N < 8): what encodeRow8 computes.
template <int N>
void encodeRowScalar(const std::uint16_t* r, const std::uint16_t* prev, const std::uint8_t* ctx,
                     std::uint16_t* cur, std::uint8_t* sym_row, std::uint16_t* srow, int sw,
                     std::vector<std::uint32_t>* escapes) {
  std::int32_t a[N];
  std::uint32_t cls[N];
  for (int s = 0; s < N; ++s) {
    a[s] = prev[s];
    cls[s] = 2;
  }
  for (int u = 0; u < sw; ++u)
    for (int s = 0; s < N; ++s) {
      const int i = u * N + s;
      const std::int32_t rank = r[i];
      const std::uint32_t z = zigzag(rank - median(a[s], prev[i], prev[i - N]));
      std::uint32_t sym = std::min(z, kEscape);
      if (rank == 0) {
        sym = kInvalid;
      } else {
        if (z >= kEscape) escapes[s].push_back(z - kEscape);
        a[s] = rank;
      }
      cur[i] = static_cast<std::uint16_t>(a[s]);
      sym_row[i] = static_cast<std::uint8_t>(sym);
      srow[i] = static_cast<std::uint16_t>((ctx[i] + cls[s]) << 8 | sym);
      cls[s] = symbolClass(sym);
    }
}

/// Pass 1, forwards: every pixel's context and symbol (context × 256 + symbol) in lane order into
/// `syms`, the escaped residuals of each strip in its own list (in the strip's coding order).
template <int N>
void laneSymbols(const std::uint16_t* raw, const std::uint16_t* to_rank, int width, int height,
                 std::uint16_t* syms, Workspace& scratch_memory) {
  const int sw = width / N;
  std::uint16_t* const r = sized(scratch_memory.ranks, static_cast<std::size_t>(width));
  std::vector<std::uint32_t>* const escapes = scratch_memory.escapes;
  for (int s = 0; s < N; ++s) escapes[s].clear();
  LaneRows<N> rows(sw);
  for (int v = 0; v < height; ++v) {
    const std::uint16_t* in = raw + static_cast<std::size_t>(v) * width;
    for (int s = 0; s < N; ++s)
      for (int u = 0; u < sw; ++u) r[u * N + s] = to_rank[in[s * sw + u]];
    const std::uint16_t* prev = rows.previousFilled();
    std::uint16_t* cur = rows.currentFilled();
    std::uint8_t* sym_row = rows.currentSymbols();
    rows.computeContexts();
    const std::uint8_t* ctx = rows.contexts();
    std::uint16_t* srow = syms + static_cast<std::size_t>(v) * width;
    if (!encodeRow8<N>(r, prev, ctx, cur, sym_row, srow, sw, escapes))
      encodeRowScalar<N>(r, prev, ctx, cur, sym_row, srow, sw, escapes);
    rows.next();
  }
}

/// Symbol counts per context (kContexts × 256) of the pixels and the escapes' three bytes.
void countSymbols(const std::uint16_t* syms, std::size_t pixels, int strips,
                  Workspace& scratch_memory) {
  std::vector<std::uint32_t>& counts = scratch_memory.counts;
  counts.assign(kContexts * 256u, 0);
  {
    // Four interleaved histograms: consecutive equal symbols would otherwise wait for each
    // other's increment.
    std::vector<std::uint32_t>& h = scratch_memory.histograms;
    h.assign(3 * kContexts * 256u, 0);
    const std::size_t stride = kContexts * 256u;
    std::size_t k = 0;
    const std::uint16_t* sp = syms;
    for (; k + 4 <= pixels; k += 4) {
      ++counts[sp[k]];
      ++h[sp[k + 1]];
      ++h[stride + sp[k + 2]];
      ++h[2 * stride + sp[k + 3]];
    }
    for (; k < pixels; ++k) ++counts[sp[k]];
    for (std::size_t c = 0; c < stride; ++c) counts[c] += h[c] + h[stride + c] + h[2 * stride + c];
  }
  for (int s = 0; s < strips; ++s)
    for (const std::uint32_t e : scratch_memory.escapes[s]) {
      ++counts[kEscapeContext * 256u + (e & 0xffu)];
      ++counts[(kEscapeContext + 1) * 256u + ((e >> 8) & 0xffu)];
      ++counts[(kEscapeContext + 2) * 256u + (e >> 16)];
    }
}

/// Each context's normalised table into `out`; returns the encoder's symbols.
std::vector<EncSymbol> writeTables(const std::vector<std::uint32_t>& counts,
                                   std::vector<std::uint8_t>& out) {
  std::vector<EncSymbol> enc(kContexts * 256u);
  std::uint32_t freq[256];
  for (int c = 0; c < kContexts; ++c) {
    normalize(&counts[c * 256u], freq);
    std::uint32_t used = 0;
    for (int s = 0; s < 256; ++s) used += freq[s] != 0;
    putVarint(out, used);
    int previous = -1;
    std::uint32_t start = 0;
    for (int s = 0; s < 256; ++s) {
      if (freq[s] == 0) continue;
      out.push_back(static_cast<std::uint8_t>(s - previous - 1));
      putVarint(out, freq[s]);
      previous = s;
      enc[c * 256u + static_cast<unsigned>(s)] = encSymbol(start, freq[s]);
      start += freq[s];
    }
  }
  return enc;
}

/// Pass 2, backwards through the decoding order (rows, then columns, then strips), into a word
/// buffer filled from its end (at most one word per symbol), then appended to `out`.
template <int N>
void writeWords(const std::uint16_t* syms, std::size_t pixels, const EncSymbol* e,
                Workspace& scratch_memory, std::vector<std::uint8_t>& out) {
  std::vector<std::uint32_t>* const escapes = scratch_memory.escapes;
  std::size_t escape_count = 0;
  for (int s = 0; s < N; ++s) escape_count += escapes[s].size();
  const std::size_t capacity = pixels + 3 * escape_count + 2 * N + 8;
  std::uint16_t* const end = sized(scratch_memory.words, capacity) + capacity;
  std::uint16_t* p = end;
  std::uint32_t x[N];
  std::size_t escape_at[N];
  for (int s = 0; s < N; ++s) {
    x[s] = kStateLow;
    escape_at[s] = escapes[s].size();
  }
  for (std::size_t k = pixels; k >= static_cast<std::size_t>(N); k -= N)
    encodeColumn(x, escapes, escape_at, syms + k - N, e, p, ReverseIndex<N>());
  for (int s = N - 1; s >= 0; --s) {
    *--p = static_cast<std::uint16_t>(x[s] >> 16);
    *--p = static_cast<std::uint16_t>(x[s]);
  }
  const std::size_t at = out.size();
  out.resize(at + 2 * static_cast<std::size_t>(end - p));
  std::uint8_t* o = out.data() + at;
  for (; p != end; ++p) {
    *o++ = static_cast<std::uint8_t>(*p);
    *o++ = static_cast<std::uint8_t>(*p >> 8);
  }
}

template <int N>
void encodeStrips(const std::uint16_t* raw, const std::uint16_t* to_rank, int width, int height,
                  std::vector<std::uint8_t>& out) {
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  Workspace& scratch_memory = workspace();
  std::uint16_t* const syms = sized(scratch_memory.syms, pixels);
  laneSymbols<N>(raw, to_rank, width, height, syms, scratch_memory);
  countSymbols(syms, pixels, N, scratch_memory);
  const std::vector<EncSymbol> enc = writeTables(scratch_memory.counts, out);
  writeWords<N>(syms, pixels, enc.data(), scratch_memory, out);
}

/// One rANS decoding step; returns the table entry (symbol in bits 0-7, its class in 30-31).
MAPFUSE_RANS8_INLINE std::uint32_t ransGet(std::uint32_t& x, const std::uint16_t*& p,
                                           const std::uint32_t* table, std::uint32_t ctx) {
  const std::uint32_t entry = table[(ctx << kScaleBits) + (x & (kTotal - 1))];
  x = (((entry >> 8) & (kTotal - 1)) + 1) * (x >> kScaleBits) + ((entry >> 19) & (kTotal - 1));
  if (x < kStateLow) x = x << 16 | *p++;
  return entry;
}

struct StripState {
  std::uint32_t x = 0;
  std::uint32_t cls = 0;
};

struct SymbolPass {
  const std::uint32_t* table;
  const std::uint8_t* ctx;
  std::uint8_t* sym;
  std::uint32_t* escape;
};

MAPFUSE_RANS8_INLINE void decodeSymbol(StripState& st, std::size_t i, const SymbolPass& sp,
                                       const std::uint16_t*& p) {
  const std::uint32_t entry = ransGet(st.x, p, sp.table, sp.ctx[i] + st.cls);
  const std::uint32_t sym = entry & 0xffu;
  if (sym == kEscape) {
    std::uint32_t z = ransGet(st.x, p, sp.table, kEscapeContext) & 0xffu;
    z |= (ransGet(st.x, p, sp.table, kEscapeContext + 1) & 0xffu) << 8;
    z |= (ransGet(st.x, p, sp.table, kEscapeContext + 2) & 0xffu) << 16;
    sp.escape[i] = z + kEscape;
  }
  sp.sym[i] = static_cast<std::uint8_t>(sym);
  st.cls = entry >> 30;
}

/// Pixel u of every strip, strip 0 first (a fold, so that the states stay in registers).
template <std::size_t... I>
MAPFUSE_RANS8_INLINE void decodeSymbols(StripState* st, std::size_t i0, const SymbolPass& sp,
                                        const std::uint16_t*& p, std::index_sequence<I...>) {
  (decodeSymbol(st[I], i0 + I, sp, p), ...);
}

/// Decoder value pass of one row: lane-ordered ranks (0 = invalid) into `rank` and the filled
/// ranks into `cur`. Returns false when a rank is above max_rank (corrupt data).
template <int N>
bool decodeValues(const std::uint16_t* prev, std::uint16_t* cur, const std::uint8_t* sym,
                  const std::uint32_t* escape, std::uint16_t* rank, int sw,
                  std::uint32_t max_rank) {
#if defined(__SSE2__) && !defined(MAPFUSE_RANS8_SCALAR)
  if constexpr (N == 8) {
    const __m128i bias = _mm_set1_epi16(kBias);
    const __m128i zero = _mm_setzero_si128();
    const __m128i one = _mm_set1_epi16(1);
    const __m128i k254 = _mm_set1_epi16(254);
    const __m128i k255 = _mm_set1_epi16(255);
    const __m128i limit = _mm_set1_epi16(static_cast<short>(max_rank ^ 0x8000u));
    const auto load = [](const std::uint16_t* q) {
      return _mm_loadu_si128(reinterpret_cast<const __m128i*>(q));
    };
    __m128i a = _mm_xor_si128(load(prev), bias);
    __m128i bad = zero;
    for (int u = 0; u < sw; ++u) {
      const int i = u * 8;
      const __m128i b = _mm_xor_si128(load(prev + i), bias);
      const __m128i c = _mm_xor_si128(load(prev + i - 8), bias);
      const __m128i z =
          _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(sym + i)), zero);
      __m128i res = _mm_xor_si128(_mm_srli_epi16(z, 1), _mm_sub_epi16(zero, _mm_and_si128(z, one)));
      const __m128i esc = _mm_cmpeq_epi16(z, k254);
      if (_mm_movemask_epi8(esc) != 0) {
        alignas(16) std::uint16_t rv[8];
        _mm_store_si128(reinterpret_cast<__m128i*>(rv), res);
        for (int s = 0; s < 8; ++s)
          if (sym[i + s] == kEscape)
            rv[s] = static_cast<std::uint16_t>(unzigzag(escape[i + s]));  // modulo 2^16
        res = _mm_load_si128(reinterpret_cast<const __m128i*>(rv));
      }
      const __m128i value = _mm_add_epi16(predict8(a, b, c), res);  // biased
      const __m128i inv = _mm_cmpeq_epi16(z, k255);
      a = select8(inv, a, value);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(cur + i), _mm_xor_si128(a, bias));
      bad = _mm_or_si128(bad, _mm_andnot_si128(inv, _mm_cmpgt_epi16(value, limit)));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(rank + i),
                       _mm_andnot_si128(inv, _mm_xor_si128(value, bias)));
    }
    return _mm_movemask_epi8(bad) == 0;
  }
#endif
  std::int32_t a[N];
  for (int s = 0; s < N; ++s) a[s] = prev[s];
  std::uint32_t ok = 1;
  for (int u = 0; u < sw; ++u)
    for (int s = 0; s < N; ++s) {
      const int i = u * N + s;
      const std::uint32_t sy = sym[i];
      const std::uint32_t z = sy == kEscape ? escape[i] : sy;
      // Modulo 2^16 like the SIMD path: a valid stream never wraps.
      const auto value =
          static_cast<std::uint16_t>(median(a[s], prev[i], prev[i - N]) + unzigzag(z));
      const bool valid = sy != kInvalid;
      a[s] = valid ? value : a[s];
      cur[i] = static_cast<std::uint16_t>(a[s]);
      rank[i] = valid ? value : 0;
      ok &= static_cast<std::uint32_t>(rank[i] <= max_rank);
    }
  return ok != 0;
}

template <int N>
void decodeStrips(const std::uint16_t* words, std::size_t word_count, const std::uint32_t* table,
                  const float* metres, std::uint32_t max_rank, int width, int height, float* out) {
  const int sw = width / N;
  const std::uint16_t* p = words + 2 * N;
  // Words past `end` read as zeros (padding of more than a row's worth); the position is
  // checked once per row.
  const std::uint16_t* const end = words + word_count;
  StripState st[N];
  for (int s = 0; s < N; ++s) {
    st[s].x = words[2 * s] | static_cast<std::uint32_t>(words[2 * s + 1]) << 16;
    if (st[s].x < kStateLow || st[s].x >= (1u << 31)) corrupt("corrupt data (initial state)");
  }
  Workspace& scratch_memory = workspace();
  LaneRows<N> rows(sw);
  std::uint32_t* const escape = sized(scratch_memory.escape_row, static_cast<std::size_t>(width));
  std::uint16_t* const rank = sized(scratch_memory.ranks, static_cast<std::size_t>(width));
  for (int v = 0; v < height; ++v) {
    rows.computeContexts();
    const SymbolPass sp{table, rows.contexts(), rows.currentSymbols(), escape};
    for (int s = 0; s < N; ++s) st[s].cls = 2;
    for (std::size_t i = 0; i < static_cast<std::size_t>(width); i += N)
      decodeSymbols(st, i, sp, p, std::make_index_sequence<N>());
    if (p > end) corrupt("truncated data");
    if (!decodeValues<N>(rows.previousFilled(), rows.currentFilled(), rows.currentSymbols(), escape,
                         rank, sw, max_rank))
      corrupt("corrupt data (rank out of range)");
    float* o = out + static_cast<std::size_t>(v) * width;
    for (int s = 0; s < N; ++s) {
      const std::uint16_t* k = rank + s;
      float* os = o + s * sw;
      for (int u = 0; u < sw; ++u) os[u] = metres[k[u * N]];
    }
    rows.next();
  }
  if (p != end) corrupt("corrupt data (stream length)");
  for (int s = 0; s < N; ++s)
    if (st[s].x != kStateLow) corrupt("corrupt data (final state)");
}

/// Container header: magic, u16 divisor, u32 pixel count (little endian).
constexpr std::size_t kContainerHeader = 10;
constexpr char kMagic[] = "MFN8";

void putU16(std::vector<std::uint8_t>& out, std::uint32_t v) {
  out.push_back(static_cast<std::uint8_t>(v));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
std::uint32_t getU16(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8;
}
std::uint32_t getU32(const std::uint8_t* p) {
  return getU16(p) | getU16(p + 2) << 16;
}

void encodeBody(const std::uint16_t* raw, int width, int height, std::vector<std::uint8_t>& out) {
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  const int strips = stripsFor(width);
  const std::uint16_t* const to_rank = writeStream(raw, pixels, strips, workspace(), out);
  if (strips == 8)
    encodeStrips<8>(raw, to_rank, width, height, out);
  else if (strips == 4)
    encodeStrips<4>(raw, to_rank, width, height, out);
  else if (strips == 2)
    encodeStrips<2>(raw, to_rank, width, height, out);
  else
    encodeStrips<1>(raw, to_rank, width, height, out);
}

DepthImage decodeBody(const std::uint8_t* data, std::size_t size, int width, int height,
                      double units_per_metre) {
  const std::string what(kWhat);  // ByteReader keeps a reference
  ByteReader in(data, size, what);
  const DecodeInput d = readStream(in, width, 8, units_per_metre, workspace(), kWhat);
  DepthImage out(width, height);
  if (d.strips == 8)
    decodeStrips<8>(d.words, d.word_count, d.table, d.metres, d.max_rank, width, height,
                    out.data());
  else if (d.strips == 4)
    decodeStrips<4>(d.words, d.word_count, d.table, d.metres, d.max_rank, width, height,
                    out.data());
  else if (d.strips == 2)
    decodeStrips<2>(d.words, d.word_count, d.table, d.metres, d.max_rank, width, height,
                    out.data());
  else
    decodeStrips<1>(d.words, d.word_count, d.table, d.metres, d.max_rank, width, height,
                    out.data());
  return out;
}

}  // namespace

std::vector<std::uint8_t> PaletteRans8::doEncode(const std::uint16_t* units, int width,
                                                 int height) const {
  // Into a buffer kept per thread, then copied at its exact size: the buffer's capacity (a raw
  // image's worth) is neither allocated per call nor carried by the keyframe.
  thread_local std::vector<std::uint8_t> buffer;
  buffer.clear();
  for (int k = 0; k < 4; ++k) buffer.push_back(static_cast<std::uint8_t>(kMagic[k]));
  putU16(buffer, 1);  // the container's divisor field; palette ranks need none
  putU32(buffer, static_cast<std::uint32_t>(static_cast<std::size_t>(width) * height));
  encodeBody(units, width, height, buffer);
  return std::vector<std::uint8_t>(buffer.begin(), buffer.end());
}

DepthImage PaletteRans8::doDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                                  double units_per_metre) const {
  if (size < kContainerHeader) corrupt("truncated data (no header)");
  if (std::memcmp(data, kMagic, 4) != 0) {
    // A dropped format sent under this name (its bytes renamed): say which it is.
    if (const char* dropped = droppedFormatOfMagic(data, size)) throwDroppedFormat(dropped);
    corrupt("corrupt data (wrong magic)");
  }
  if (getU16(data + 4) != 1) corrupt("corrupt data (divisor)");
  const std::uint32_t count = getU32(data + 6);
  if (count != static_cast<std::uint32_t>(width) * static_cast<std::uint32_t>(height))
    corrupt(std::to_string(count) + " pixels, expected " + std::to_string(width) + "x" +
            std::to_string(height));
  return decodeBody(data + kContainerHeader, size - kContainerHeader, width, height,
                    units_per_metre);
}

}  // namespace mapfuse::codec
