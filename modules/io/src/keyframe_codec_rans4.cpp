// palette_rans4: palette ranks, a median edge predictor and interleaved rANS (J. Duda 2013; the
// 32-bit state / 16-bit word variant of F. Giesen's ryg_rans) with static per-context tables sent
// in the stream.
//
// Why a second rANS format (palette_rans stays decodable): palette_rans decodes one serial chain
// per pixel (the context needs the rank just decoded on the left, the table entry the context,
// the next state the entry) and ~100 instructions per pixel of prediction, validity cases and
// context. Here:
// - the image is cut into N = 4 (2, 1 for narrow or odd widths) vertical strips, each with its
//   own rANS state; the decoder walks the strips in lockstep (pixel u of strip 0, 1, 2, 3, then
//   u + 1): four independent chains that the CPU overlaps. All states share one word stream; the
//   encoder codes the symbols in exactly the reverse order, which is all interleaved rANS needs.
// - the context of a pixel comes from the row above (its activity, whether its residual was
//   non-zero, whether it was valid) and the class of the left pixel's symbol (zero residual,
//   non-zero, invalid) — never from the left pixel's value. So a row is decoded in three simple
//   passes: contexts (from the previous row alone), symbols (the rANS chains: one lookup, one
//   multiply per pixel), values (the median predictor: a few min/max per pixel).
// - invalid pixels are a symbol of their own (no run lengths) and hold the left valid rank
//   ("filled"), so the predictor needs no validity cases.
// On 7-Scenes depth this model is as good as palette_rans's (measured: the ideal code lengths of
// both are within 0.2 %).
//
// Body (after the depth container's header):
//   u8 strips N, u8 scale bits (11)
//   u32 palette count (0xffffffff: no palette, ranks are the values), u32 palette bytes, the
//       palette as ascending delta varints
//   per context (kContexts): varint used symbols, then (u8 symbol − previous symbol − 1,
//       varint frequency) pairs, frequencies summing to 2^scale
//   the word stream (u16 little endian): N initial states (u32 as two words, low first), then
//       the renormalisation words in decoding order.
// Pixel model, on filled ranks F (an invalid pixel's F is its left neighbour's, 0 above the
// image): a = left (the upper one at a strip's first column), b = up, c = up-left, d = up-right
// (b at the image's borders). Prediction: a + b − c clamped to [min(a, b), max(a, b)] (LOCO-I's
// median edge detector). Row context: 0 when the upper pixel is invalid, else 1 + 2 × bucket of
// |b−c| + |b−d| (7 buckets) + "upper residual non-zero"; context = 3 × row context + class of
// the strip's previous symbol (0 zero residual, 1 non-zero, 2 invalid or the strip's first
// column). Symbol: zig-zagged residual 0..253, 254 = escape (three more symbols in the escape
// contexts give z − 254), 255 = invalid pixel.
#include "keyframe_codec_rans4.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <utility>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include "codec_bytes.hpp"
#include "mapfuse/core/error.hpp"
#include "rans_model.hpp"

namespace mapfuse::io::detail {
namespace {

using namespace rans_model;  // NOLINT: the shared model, rans_model.hpp

const char* const kWhat = "keyframe depth (palette_rans4)";

[[noreturn]] void corrupt(const std::string& why) {
  throw InputError(std::string(kWhat) + ": " + why);
}

int stripsFor(int width) {
  if (width % 4 == 0 && width >= 32) return 4;
  if (width % 2 == 0 && width >= 16) return 2;
  return 1;
}

#if defined(__GNUC__)
#define MAPFUSE_RANS4_INLINE inline __attribute__((always_inline))
#else
#define MAPFUSE_RANS4_INLINE inline
#endif

/// Row context × kClasses of one pixel (the scalar version of contextsOf).
inline std::uint8_t contextOf(std::int32_t b, std::int32_t left, std::int32_t right,
                              std::int32_t sym) {
  const std::int32_t t = std::abs(b - left) + std::abs(b - right);
  // Activity bucket: 0, 1, 2, ≤4, ≤8, ≤16, more.
  const std::int32_t bucket = (t > 0) + (t > 1) + (t > 2) + (t > 4) + (t > 8) + (t > 16);
  const std::int32_t row_ctx = sym == kInvalid ? 0 : 1 + bucket * 2 + (sym != 0);
  return static_cast<std::uint8_t>(row_ctx * kClasses);
}

/// Row contexts × kClasses of a row from the previous row's filled ranks `f` (with the border
/// columns f[-1], f[width]) and symbols. SSE2 (x86-64's baseline) eight pixels at a time, with
/// saturating 16-bit arithmetic: the compilers' own vectorisation of the scalar code took ~19
/// instructions per pixel.
void contextsOf(const std::uint16_t* f, const std::uint8_t* symbols, std::uint8_t* ctx, int width) {
  int col = 0;
#ifdef __SSE2__
  const __m128i zero = _mm_setzero_si128();
  const __m128i k17 = _mm_set1_epi16(17);
  const __m128i invalid = _mm_set1_epi16(static_cast<short>(kInvalid));
  const auto greater = [](__m128i t, short k) { return _mm_cmpgt_epi16(t, _mm_set1_epi16(k)); };
  for (; col + 8 <= width; col += 8) {
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(f + col));
    const __m128i l = _mm_loadu_si128(reinterpret_cast<const __m128i*>(f + col - 1));
    const __m128i r = _mm_loadu_si128(reinterpret_cast<const __m128i*>(f + col + 1));
    const __m128i dl = _mm_or_si128(_mm_subs_epu16(b, l), _mm_subs_epu16(l, b));
    const __m128i dr = _mm_or_si128(_mm_subs_epu16(b, r), _mm_subs_epu16(r, b));
    __m128i t = _mm_adds_epu16(dl, dr);
    t = _mm_subs_epu16(t, _mm_subs_epu16(t, k17));  // min(t, 17): now a small signed value
    // Each comparison is −1 where true: bucket = −(sum of the six).
    const __m128i minus_bucket =
        _mm_add_epi16(_mm_add_epi16(_mm_add_epi16(greater(t, 0), greater(t, 1)),
                                    _mm_add_epi16(greater(t, 2), greater(t, 4))),
                      _mm_add_epi16(greater(t, 8), greater(t, 16)));
    const __m128i s =
        _mm_unpacklo_epi8(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(symbols + col)), zero);
    // 1 + 2 bucket + (s != 0) = 2 + 2 bucket + (s == 0 ? −1 : 0); 0 where the upper pixel is
    // invalid.
    __m128i row_ctx =
        _mm_add_epi16(_mm_sub_epi16(_mm_set1_epi16(2), _mm_add_epi16(minus_bucket, minus_bucket)),
                      _mm_cmpeq_epi16(s, zero));
    row_ctx = _mm_andnot_si128(_mm_cmpeq_epi16(s, invalid), row_ctx);
    const __m128i scaled = _mm_add_epi16(row_ctx, _mm_add_epi16(row_ctx, row_ctx));  // × 3
    _mm_storel_epi64(reinterpret_cast<__m128i*>(ctx + col), _mm_packus_epi16(scaled, zero));
  }
#endif
  for (; col < width; ++col) ctx[col] = contextOf(f[col], f[col - 1], f[col + 1], symbols[col]);
}

/// The rows the model looks at: filled ranks of the previous and the current row (with one
/// border column each side), the previous row's symbols and the current row's contexts.
class Rows {
 public:
  explicit Rows(int width)
      : width_(width),
        stride_(static_cast<std::size_t>(width) + 2),
        filled_(new std::uint16_t[2 * stride_]()),
        symbols_(new std::uint8_t[2 * static_cast<std::size_t>(width)]),
        contexts_(new std::uint8_t[static_cast<std::size_t>(width)]) {
    std::fill_n(symbols_.get(), 2 * static_cast<std::size_t>(width), std::uint8_t{kInvalid});
  }
  std::uint16_t* previousFilled() { return filled_.get() + 1 + (flip_ ? stride_ : 0); }
  std::uint16_t* currentFilled() { return filled_.get() + 1 + (flip_ ? 0 : stride_); }
  std::uint8_t* previousSymbols() { return symbols_.get() + (flip_ ? width_ : 0); }
  std::uint8_t* currentSymbols() { return symbols_.get() + (flip_ ? 0 : width_); }
  std::uint8_t* contexts() { return contexts_.get(); }

  /// Row contexts × kClasses from the previous row (filled ranks and symbols). Branch-free
  /// arithmetic only, so that the compilers vectorise it.
  void computeContexts() {
    std::uint16_t* f = previousFilled();
    f[-1] = f[0];
    f[width_] = f[width_ - 1];
    contextsOf(f, previousSymbols(), contexts_.get(), width_);
  }
  void next() { flip_ = !flip_; }

 private:
  int width_;
  std::size_t stride_;
  std::unique_ptr<std::uint16_t[]> filled_;
  std::unique_ptr<std::uint8_t[]> symbols_;
  std::unique_ptr<std::uint8_t[]> contexts_;
  bool flip_ = false;
};

/// Pixel u of every strip for the encoder's backward pass: strip N − 1 first (a fold over the
/// reversed strip indices, so that the states stay in registers).
MAPFUSE_RANS4_INLINE void encodePixel(std::uint32_t& x, std::vector<std::uint32_t>& escapes,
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

template <std::size_t... I>
MAPFUSE_RANS4_INLINE void encodeColumn(std::uint32_t* x, std::vector<std::uint32_t>* escapes,
                                       std::size_t* escape_at, const std::uint16_t* srow, int u,
                                       int sw, const EncSymbol* e, std::uint16_t*& p,
                                       StripIndices<I...>) {
  (encodePixel(x[I], escapes[I], escape_at[I], srow[static_cast<int>(I) * sw + u], e, p), ...);
}

template <int N>
void encodeStrips(const std::uint16_t* raw, const std::uint16_t* to_rank, int width, int height,
                  std::vector<std::uint8_t>& out) {
  const int sw = width / N;
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  // Pass 1, forwards: every pixel's context and symbol (context × 256 + symbol), the escaped
  // residuals of each strip in its own list (a strip's pixels are coded in the same order by
  // this pass and by the decoder).
  Workspace& scratch_memory = workspace();
  std::uint16_t* const syms = sized(scratch_memory.syms, pixels);
  std::vector<std::uint32_t>* const escapes = scratch_memory.escapes;
  for (int s = 0; s < N; ++s) escapes[s].clear();
  Rows rows(width);
  for (int v = 0; v < height; ++v) {
    const std::uint16_t* in = raw + static_cast<std::size_t>(v) * width;
    const std::uint16_t* prev = rows.previousFilled();
    std::uint16_t* cur = rows.currentFilled();
    std::uint8_t* sym_row = rows.currentSymbols();
    rows.computeContexts();
    const std::uint8_t* ctx = rows.contexts();
    std::uint16_t* srow = syms + static_cast<std::size_t>(v) * width;
    for (int s = 0; s < N; ++s) {
      const int c0 = s * sw;
      std::int32_t a = prev[c0];
      std::uint32_t cls = 2;
      for (int col = c0; col < c0 + sw; ++col) {
        const std::int32_t r = to_rank[in[col]];
        const std::uint32_t z = zigzag(r - median(a, prev[col], prev[col - 1]));
        std::uint32_t sym = std::min(z, kEscape);
        if (r == 0) {
          sym = kInvalid;
        } else {
          if (z >= kEscape) escapes[s].push_back(z - kEscape);
          a = r;
        }
        cur[col] = static_cast<std::uint16_t>(a);
        sym_row[col] = static_cast<std::uint8_t>(sym);
        srow[col] = static_cast<std::uint16_t>((ctx[col] + cls) << 8 | sym);
        cls = symbolClass(sym);
      }
    }
    rows.next();
  }

  // Tables.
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
  std::size_t escape_count = 0;
  for (int s = 0; s < N; ++s) {
    escape_count += escapes[s].size();
    for (const std::uint32_t e : escapes[s]) {
      ++counts[kEscapeContext * 256u + (e & 0xffu)];
      ++counts[(kEscapeContext + 1) * 256u + ((e >> 8) & 0xffu)];
      ++counts[(kEscapeContext + 2) * 256u + (e >> 16)];
    }
  }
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

  // Pass 2, backwards through the decoding order (rows, then columns, then strips), into a word
  // buffer filled from its end. At most one word per symbol; uninitialised on purpose (only the
  // part written is touched).
  const std::size_t capacity = pixels + 3 * escape_count + 2 * N + 8;
  std::uint16_t* const end = sized(scratch_memory.words, capacity) + capacity;
  std::uint16_t* p = end;
  std::uint32_t x[N];
  std::size_t escape_at[N];
  for (int s = 0; s < N; ++s) {
    x[s] = kStateLow;
    escape_at[s] = escapes[s].size();
  }
  const EncSymbol* const e = enc.data();
  for (int v = height - 1; v >= 0; --v) {
    const std::uint16_t* srow = syms + static_cast<std::size_t>(v) * width;
    for (int u = sw - 1; u >= 0; --u)
      encodeColumn(x, escapes, escape_at, srow, u, sw, e, p, ReverseIndex<N>());
  }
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

/// One rANS decoding step; returns the table entry (symbol in bits 0-7, its class in 30-31).
MAPFUSE_RANS4_INLINE std::uint32_t ransGet(std::uint32_t& x, const std::uint16_t*& p,
                                           const std::uint32_t* table, std::uint32_t ctx) {
  const std::uint32_t entry = table[(ctx << kScaleBits) + (x & (kTotal - 1))];
  x = (((entry >> 8) & (kTotal - 1)) + 1) * (x >> kScaleBits) + ((entry >> 19) & (kTotal - 1));
  // A branch, not a select: taken for about one symbol in ten (the bits per symbol over 16),
  // and the select costs more instructions than the branch's mispredictions.
  if (x < kStateLow) x = x << 16 | *p++;
  return entry;
}

/// What the symbol pass keeps per strip: its rANS state and the class of its last symbol.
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

MAPFUSE_RANS4_INLINE void decodeSymbol(StripState& st, int col, const SymbolPass& sp,
                                       const std::uint16_t*& p) {
  const std::uint32_t entry = ransGet(st.x, p, sp.table, sp.ctx[col] + st.cls);
  const std::uint32_t sym = entry & 0xffu;
  if (sym == kEscape) {
    std::uint32_t z = ransGet(st.x, p, sp.table, kEscapeContext) & 0xffu;
    z |= (ransGet(st.x, p, sp.table, kEscapeContext + 1) & 0xffu) << 8;
    z |= (ransGet(st.x, p, sp.table, kEscapeContext + 2) & 0xffu) << 16;
    sp.escape[col] = z + kEscape;
  }
  sp.sym[col] = static_cast<std::uint8_t>(sym);
  st.cls = entry >> 30;
}

/// Pixel u of every strip, strip 0 first (a fold, so that the strips' states stay in registers).
template <std::size_t... I>
MAPFUSE_RANS4_INLINE void decodeSymbols(StripState* st, int u, int sw, const SymbolPass& sp,
                                        const std::uint16_t*& p, std::index_sequence<I...>) {
  (decodeSymbol(st[I], static_cast<int>(I) * sw + u, sp, p), ...);
}

struct ValuePass {
  const std::uint16_t* prev;
  std::uint16_t* cur;
  const std::uint8_t* sym;
  const std::uint32_t* escape;
  const float* metres;
  float* out;
};

/// One pixel of the value pass; `a` is the strip's filled left rank. Returns 0 for a rank out of
/// range (corrupt data), else 1.
MAPFUSE_RANS4_INLINE std::uint32_t decodeValue(std::int32_t& a, int col, const ValuePass& vp,
                                               std::uint32_t max_rank) {
  const std::uint32_t sym = vp.sym[col];
  const std::uint32_t z = sym == kEscape ? vp.escape[col] : sym;
  const std::int32_t value = median(a, vp.prev[col], vp.prev[col - 1]) + unzigzag(z);
  const bool valid = sym != kInvalid;
  const auto rank = static_cast<std::uint32_t>(valid ? value : 0);
  a = valid ? value : a;
  vp.cur[col] = static_cast<std::uint16_t>(a);
  vp.out[col] = vp.metres[std::min(rank, max_rank)];
  return static_cast<std::uint32_t>(rank <= max_rank);
}

template <std::size_t... I>
MAPFUSE_RANS4_INLINE std::uint32_t decodeValues(std::int32_t* a, int u, int sw, const ValuePass& vp,
                                                std::uint32_t max_rank, std::index_sequence<I...>) {
  return (decodeValue(a[I], static_cast<int>(I) * sw + u, vp, max_rank) & ...);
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
  Rows rows(width);
  std::vector<std::uint32_t> escape(static_cast<std::size_t>(width), 0);
  for (int v = 0; v < height; ++v) {
    rows.computeContexts();
    const SymbolPass sp{table, rows.contexts(), rows.currentSymbols(), escape.data()};
    for (int s = 0; s < N; ++s) st[s].cls = 2;
    for (int u = 0; u < sw; ++u) decodeSymbols(st, u, sw, sp, p, std::make_index_sequence<N>());
    if (p > end) corrupt("truncated data");

    const ValuePass vp{rows.previousFilled(),
                       rows.currentFilled(),
                       rows.currentSymbols(),
                       escape.data(),
                       metres,
                       out + static_cast<std::size_t>(v) * width};
    std::int32_t a[N];
    for (int s = 0; s < N; ++s) a[s] = vp.prev[s * sw];
    std::uint32_t ok = 1;
    for (int u = 0; u < sw; ++u)
      ok &= decodeValues(a, u, sw, vp, max_rank, std::make_index_sequence<N>());
    if (!ok) corrupt("corrupt data (rank out of range)");
    rows.next();
  }
  if (p != end) corrupt("corrupt data (stream length)");
  for (int s = 0; s < N; ++s)
    if (st[s].x != kStateLow) corrupt("corrupt data (final state)");
}

}  // namespace

void rans4Encode(const std::uint16_t* raw, int width, int height, std::vector<std::uint8_t>& out) {
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  const int strips = stripsFor(width);
  const std::uint16_t* const to_rank = writeStream(raw, pixels, strips, workspace(), out);
  if (strips == 4)
    encodeStrips<4>(raw, to_rank, width, height, out);
  else if (strips == 2)
    encodeStrips<2>(raw, to_rank, width, height, out);
  else
    encodeStrips<1>(raw, to_rank, width, height, out);
}

DepthImage rans4Decode(const std::uint8_t* data, std::size_t size, int width, int height,
                       double units_per_metre) {
  const std::string what(kWhat);  // ByteReader keeps a reference
  ByteReader in(data, size, what);
  const DecodeInput d = readStream(in, width, 4, units_per_metre, workspace(), kWhat);
  DepthImage out(width, height);
  if (d.strips == 4)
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

}  // namespace mapfuse::io::detail
