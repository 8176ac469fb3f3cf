#include "mapfuse/io/keyframe_codec.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <utility>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "codec_bytes.hpp"
#include "jpeg_codec.hpp"
#include "keyframe_codec_rans4.hpp"
#include "keyframe_codec_rans8.hpp"
#include "mapfuse/core/error.hpp"

#ifdef MAPFUSE_HAVE_ZSTD
#include <zstd.h>
#endif

namespace mapfuse::io::detail {

/// Defined in image_io.cpp: the size a PNG (IHDR) or JPEG (SOFn) header states, without decoding.
struct EncodedSize {
  enum Kind { kOther, kRead, kCorrupt } kind;
  std::uint32_t width = 0, height = 0;
};
EncodedSize encodedImageSize(const std::uint8_t* data, std::size_t size);

}  // namespace mapfuse::io::detail

namespace mapfuse::io {
using detail::ByteReader;
using detail::putU32;
using detail::putVarint;
using detail::unzigzag;
using detail::zigzag;

namespace {

constexpr std::size_t kHeaderBytes = 160;  // ids, stamps, intrinsics, pose, codec names

/// At most 16 Mpixel per image, as for the depth size and dataset images.
constexpr long long kMaxPixels = 1ll << 24;

/// Decodes a PNG or JPEG after checking the size its header states: the expected one when given
/// (`width` > 0), else at most kMaxPixels. cv::imdecode allocates and decodes whatever a header
/// claims, so a few hundred bytes could cost minutes and gigabytes (fuzz findings
/// image/decode-bomb-128s, keyframe_codec/huge-size-17s).
cv::Mat decodeMat(const std::uint8_t* data, std::size_t size, int flags, const char* what,
                  int width = 0, int height = 0) {
  if (size == 0) throw InputError(std::string("keyframe ") + what + ": no data");
  const auto s = detail::encodedImageSize(data, size);
  if (s.kind != detail::EncodedSize::kRead)
    throw InputError(std::string("keyframe ") + what + ": not a PNG or JPEG image");
  const std::string claimed = std::to_string(s.width) + "x" + std::to_string(s.height);
  if (width > 0 && (s.width != static_cast<std::uint32_t>(width) ||
                    s.height != static_cast<std::uint32_t>(height)))
    throw InputError(std::string("keyframe ") + what + ": " + claimed + " image, expected " +
                     std::to_string(width) + "x" + std::to_string(height));
  if (s.width == 0 || s.height == 0 ||
      std::uint64_t{s.width} * s.height > static_cast<std::uint64_t>(kMaxPixels))
    throw InputError(std::string("keyframe ") + what + ": bad size " + claimed);
  cv::Mat m;
  try {
    m = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data)),
                     flags);
  } catch (const cv::Exception& e) {
    throw InputError(std::string("keyframe ") + what + ": corrupt data (" + e.what() + ")");
  }
  if (m.empty()) throw InputError(std::string("keyframe ") + what + ": corrupt or truncated data");
  return m;
}

/// RGB <-> BGR (the same swap both ways): our images are RGB, OpenCV's codecs BGR. OpenCV's
/// vectorised conversion: a byte loop cost ~0.2 ms per 640x480 image each way.
void swapRedBlue(const std::uint8_t* in, std::uint8_t* out, int width, int height) {
  const cv::Mat src(height, width, CV_8UC3, const_cast<std::uint8_t*>(in));
  cv::Mat dst(height, width, CV_8UC3, out);
  cv::cvtColor(src, dst, cv::COLOR_BGR2RGB);
}

/// Runs `first` on a second thread and `second` on this one when `parallel`, else both here;
/// rethrows the first's exception.
template <class A, class B>
void runBoth(bool parallel, A&& first, B&& second) {
  if (!parallel) {
    first();
    second();
    return;
  }
  std::exception_ptr error;
  std::thread t([&] {
    try {
      first();
    } catch (...) {
      error = std::current_exception();
    }
  });
  try {
    second();
  } catch (...) {
    t.join();
    throw;
  }
  t.join();
  if (error) std::rethrow_exception(error);
}

std::vector<std::uint8_t> encodeMat(const cv::Mat& m, const std::string& ext,
                                    const std::vector<int>& params, const char* what) {
  std::vector<std::uint8_t> out;
  if (!cv::imencode(ext, m, out, params))
    throw InputError(std::string("keyframe ") + what + ": encoding failed");
  return out;
}

}  // namespace

std::size_t EncodedKeyframe::bytes() const {
  return kHeaderBytes + depth.size() + color.size();
}

std::string KeyframeCodecOptions::validate() const {
  bool known = false;
  for (const auto& c : depthCodecs()) known = known || c == depth_codec;
  if (!known) return "unknown depth codec '" + depth_codec + "'";
  if (color_codec != "jpeg" && color_codec != "png" && color_codec != "none")
    return "unknown colour codec '" + color_codec + "' (jpeg, png, none)";
  if (jpeg_quality < 1 || jpeg_quality > 100) return "jpeg_quality must be in 1..100";
  if (threads < 1 || threads > 2) return "threads must be 1 or 2";
  if (!(depth_units_per_metre > 0.0) || !std::isfinite(depth_units_per_metre))
    return "depth_units_per_metre must be positive";
  return "";
}

std::vector<std::string> depthCodecs() {
  // The fuzz target and its seeds address these by index (4 bits): new codecs go last.
  std::vector<std::string> names{"png", "rvl", "palette_rans4", "palette_rans", "palette_rc"};
#ifdef MAPFUSE_HAVE_ZSTD
  names.emplace_back("zstd");
  names.emplace_back("rvl_zstd");
  names.emplace_back("palette_zstd");
#endif
  // The default (keyframe_codec_rans8.cpp); last, so that the indices of the
  // older codecs stay.
  names.emplace_back("palette_rans8");
  return names;
}

namespace {

bool knownDepthCodec(const std::string& codec) {
  for (const auto& c : depthCodecs())
    if (c == codec) return true;
  return false;
}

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

// --- Our own depth containers ---------------------------------------------------------------
// header: 4-byte magic, u16 divisor, u32 pixel count (little endian), then the payload.
// The divisor is the greatest common divisor of the valid values: millimetre sensors stored at
// 5000 units per metre are multiples of 5, and dividing first keeps the deltas as small as the
// sensor's own (lossless: raw = stored * divisor).
constexpr std::size_t kContainerHeader = 10;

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

std::uint16_t commonDivisor(const std::vector<std::uint16_t>& raw) {
  std::uint32_t g = 0;
  for (const std::uint16_t v : raw) {
    if (v == 0) continue;
    std::uint32_t a = v, b = g;
    while (b != 0) {
      const std::uint32_t t = a % b;
      a = b;
      b = t;
    }
    g = a;
    if (g == 1) break;
  }
  return static_cast<std::uint16_t>(g == 0 ? 1 : g);
}

// RVL (A. D. Wilson, "Fast Lossless Depth Image Compression", ISS 2017): the image as alternating
// runs of zeros and of valid pixels; run lengths and the zig-zagged differences between
// consecutive valid pixels are written as variable-length nibbles (3 value bits + 1 continue bit).
class NibbleWriter {
 public:
  explicit NibbleWriter(std::vector<std::uint8_t>& out) : out_(out) {}
  void put(std::uint32_t value) {
    do {
      std::uint32_t nibble = value & 0x7u;
      value >>= 3;
      if (value != 0) nibble |= 0x8u;
      if (half_) {
        out_.back() = static_cast<std::uint8_t>(out_.back() | nibble);
      } else {
        out_.push_back(static_cast<std::uint8_t>(nibble << 4));
      }
      half_ = !half_;
    } while (value != 0);
  }

 private:
  std::vector<std::uint8_t>& out_;
  bool half_ = false;
};

class NibbleReader {
 public:
  NibbleReader(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint32_t get() {
    std::uint32_t value = 0;
    for (int shift = 0;; shift += 3) {
      if (shift > 30) throw InputError("keyframe depth (rvl): corrupt data (value too long)");
      const std::size_t byte = pos_ >> 1;
      if (byte >= size_) throw InputError("keyframe depth (rvl): truncated data");
      const std::uint32_t nibble =
          (pos_ & 1u) ? (data_[byte] & 0xfu) : static_cast<std::uint32_t>(data_[byte] >> 4);
      ++pos_;
      value |= (nibble & 0x7u) << shift;
      if (!(nibble & 0x8u)) return value;
    }
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

void rvlEncode(const std::vector<std::uint16_t>& raw, std::uint16_t divisor,
               std::vector<std::uint8_t>& out) {
  NibbleWriter w(out);
  const std::size_t n = raw.size();
  std::int32_t previous = 0;
  std::size_t i = 0;
  while (i < n) {
    std::size_t zeros = 0;
    while (i + zeros < n && raw[i + zeros] == 0) ++zeros;
    std::size_t valid = 0;
    while (i + zeros + valid < n && raw[i + zeros + valid] != 0) ++valid;
    w.put(static_cast<std::uint32_t>(zeros));
    w.put(static_cast<std::uint32_t>(valid));
    for (std::size_t k = i + zeros; k < i + zeros + valid; ++k) {
      const std::int32_t v = raw[k] / divisor;
      const std::int32_t delta = v - previous;
      w.put((static_cast<std::uint32_t>(delta) << 1) ^
            static_cast<std::uint32_t>(delta >> 31));  // zig-zag
      previous = v;
    }
    i += zeros + valid;
  }
}

void rvlDecode(const std::uint8_t* data, std::size_t size, std::uint16_t divisor,
               std::vector<std::uint16_t>& raw) {
  NibbleReader r(data, size);
  const std::size_t n = raw.size();
  std::int32_t previous = 0;
  std::size_t i = 0;
  while (i < n) {
    const std::uint32_t zeros = r.get();
    const std::uint32_t valid = r.get();
    if (zeros > n - i || valid > n - i - zeros)
      throw InputError("keyframe depth (rvl): corrupt data (run beyond the image)");
    std::fill_n(raw.begin() + static_cast<std::ptrdiff_t>(i), zeros, std::uint16_t{0});
    i += zeros;
    for (std::uint32_t k = 0; k < valid; ++k, ++i) {
      const std::uint32_t z = r.get();
      const std::int32_t delta =
          static_cast<std::int32_t>(z >> 1) ^ -static_cast<std::int32_t>(z & 1u);
      // 64-bit: a corrupt delta (up to +-2^30) must not overflow before the range check.
      const std::int64_t next = static_cast<std::int64_t>(previous) + delta;
      const std::int64_t value = next * divisor;
      if (next <= 0 || value > 65535)
        throw InputError("keyframe depth (rvl): corrupt data (value out of range)");
      previous = static_cast<std::int32_t>(next);
      raw[i] = static_cast<std::uint16_t>(value);
    }
    if (zeros == 0 && valid == 0 && i < n)
      throw InputError("keyframe depth (rvl): corrupt data (empty run)");
  }
}

#ifdef MAPFUSE_HAVE_ZSTD
constexpr int kZstdLevel = 1;  // levels above 1 cost encode time for a few percent (bench codec)

std::vector<std::uint8_t> zstdCompress(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> out(ZSTD_compressBound(size));
  const std::size_t n = ZSTD_compress(out.data(), out.size(), data, size, kZstdLevel);
  if (ZSTD_isError(n))
    throw InputError(std::string("keyframe depth (zstd): ") + ZSTD_getErrorName(n));
  out.resize(n);
  return out;
}

void zstdDecompress(const std::uint8_t* data, std::size_t size, std::uint8_t* out,
                    std::size_t expected, const char* what) {
  const unsigned long long content = ZSTD_getFrameContentSize(data, size);
  if (content == ZSTD_CONTENTSIZE_ERROR || content == ZSTD_CONTENTSIZE_UNKNOWN)
    throw InputError(std::string("keyframe depth (") + what + "): corrupt data (no zstd frame)");
  if (content != expected)
    throw InputError(std::string("keyframe depth (") + what + "): corrupt data (frame holds " +
                     std::to_string(content) + " bytes, expected " + std::to_string(expected) +
                     ")");
  const std::size_t n = ZSTD_decompress(out, expected, data, size);
  if (ZSTD_isError(n) || n != expected)
    throw InputError(std::string("keyframe depth (") + what + "): corrupt or truncated data (" +
                     (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "short frame") + ")");
}
#endif

// palette_zstd: the codec chosen by `mapfuse bench codec` on Kinect data. Structured-light depth
// takes few distinct values (the sensor quantizes disparity, so a frame of 7-Scenes holds ~300
// different millimetre values); replacing each value by its rank among them makes neighbouring
// differences tiny at every range. Ranks are predicted by the median edge detector of LOCO-I
// (Weinberger et al. 2000) from the left, upper and upper-left valid neighbours, the residuals
// are one byte each (escaped when large), the validity mask travels as RVL-style runs, and zstd
// entropy-codes the lot. palette_rc and palette_rans share the ranks, the prediction and the runs
// (scanRanks / decodeRanks below) and differ only in the entropy coder.
constexpr std::uint32_t kMaxPalette = 4096;  // more distinct values: ranks = values (no palette)
constexpr std::uint32_t kNoPalette = 0xffffffffu;

/// Ranks of a width×height image with a zero border (one column to the left, one row above):
/// the left, upper and upper-left neighbours of every pixel are read without bounds tests, and a
/// neighbour outside the image reads as 0 (invalid), as at a hole.
class RankImage {
 public:
  /// `zeroed`: every pixel starts as 0 (a decoder), else only the border does (an encoder that
  /// writes every pixel).
  RankImage(int width, int height, bool zeroed)
      : width_(width),
        height_(height),
        stride_(static_cast<std::size_t>(width) + 1),
        data_(zeroed ? new std::uint16_t[stride_ * (static_cast<std::size_t>(height) + 1)]()
                     : new std::uint16_t[stride_ * (static_cast<std::size_t>(height) + 1)]) {
    if (zeroed) return;
    std::fill_n(data_.get(), stride_, std::uint16_t{0});
    for (int v = 1; v <= height; ++v) data_[static_cast<std::size_t>(v) * stride_] = 0;
  }
  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t stride() const { return stride_; }
  std::uint16_t* row(int v) {
    return data_.get() + (static_cast<std::size_t>(v) + 1) * stride_ + 1;
  }
  const std::uint16_t* row(int v) const {
    return data_.get() + (static_cast<std::size_t>(v) + 1) * stride_ + 1;
  }
  /// Pixel `i` in scan order.
  std::uint16_t* at(std::size_t i) {
    const auto w = static_cast<std::size_t>(width_);
    return row(static_cast<int>(i / w)) + i % w;
  }

 private:
  int width_, height_;
  std::size_t stride_;
  std::unique_ptr<std::uint16_t[]> data_;
};

/// The next pixel in scan order: the end of a row steps over the next row's border column.
template <class T>
inline void stepPixel(T*& p, int& u, int width) {
  ++p;
  if (++u == width) {
    u = 0;
    ++p;
  }
}

/// Context bucket of the neighbourhood activity d = |a-c| + |b-c| + |a-b|: 0, 1, 2, ≤4, ≤8, ≤16,
/// more.
constexpr std::uint8_t kActivityBucket[18] = {0, 1, 2, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 5, 5, 5, 5, 6};
constexpr int kIncompleteBucket = 7;

struct Prediction {
  std::int32_t rank;  ///< predicted rank
  int bucket;         ///< 0..6: how busy the valid neighbourhood is; 7: incomplete
};

/// LOCO-I median edge predictor over the left (a), upper (b) and upper-left (c) neighbours when
/// all three are valid; else the left, the upper, then `last` (the previous valid rank in scan
/// order). 0 = invalid (or outside the image).
inline Prediction predict(std::int32_t a, std::int32_t b, std::int32_t c, std::int32_t last) {
  if (a != 0 && b != 0 && c != 0) {
    const std::int32_t hi = std::max(a, b), lo = std::min(a, b);
    const std::int32_t d = std::abs(a - c) + std::abs(b - c) + (hi - lo);
    return {c >= hi ? lo : (c <= lo ? hi : a + b - c), kActivityBucket[std::min(d, 17)]};
  }
  return {a != 0 ? a : (b != 0 ? b : last), kIncompleteBucket};
}

/// The palette of a frame: its distinct valid values ascending, as delta varints; `count` is
/// kNoPalette when there are more than kMaxPalette (then ranks are the values themselves).
struct PaletteHeader {
  std::uint32_t count = kNoPalette;
  std::vector<std::uint8_t> varints;
};

/// Replaces every value by its rank among the frame's distinct values (0 stays 0).
PaletteHeader rankValues(const std::vector<std::uint16_t>& raw, RankImage& ranks) {
  std::vector<std::uint8_t> seen(65536, 0);
  for (const std::uint16_t v : raw) seen[v] = 1;
  seen[0] = 0;
  std::uint32_t distinct = 0;
  for (const std::uint8_t s : seen) distinct += s;
  PaletteHeader h;
  std::vector<std::uint16_t> to_rank(65536, 0);
  if (distinct <= kMaxPalette) {
    std::uint32_t k = 0, previous = 0;
    for (std::uint32_t v = 1; v < 65536; ++v)
      if (seen[v]) {
        to_rank[v] = static_cast<std::uint16_t>(++k);
        putVarint(h.varints, v - previous);
        previous = v;
      }
    h.count = k;
  } else {
    for (std::uint32_t v = 0; v < 65536; ++v) to_rank[v] = static_cast<std::uint16_t>(v);
  }
  const int w = ranks.width();
  for (int v = 0; v < ranks.height(); ++v) {
    const std::uint16_t* in = raw.data() + static_cast<std::size_t>(v) * w;
    std::uint16_t* out = ranks.row(v);
    for (int u = 0; u < w; ++u) out[u] = to_rank[in[u]];
  }
  return h;
}

/// Reads a palette of `count` values (kNoPalette: none) from `bytes`; index 0 is "invalid".
/// Empty for "no palette". `max_rank` is the largest rank a valid pixel may have.
std::vector<std::uint16_t> readPalette(std::uint32_t count, ByteReader bytes,
                                       const std::string& what, std::int32_t& max_rank) {
  std::vector<std::uint16_t> palette;
  if (count == kNoPalette) {
    max_rank = 65535;
    return palette;
  }
  if (count > kMaxPalette) throw InputError(what + ": corrupt data (palette size)");
  palette.reserve(count + 1);
  palette.push_back(0);
  std::uint32_t value = 0;
  for (std::uint32_t r = 0; r < count; ++r) {
    value += bytes.varint();
    if (value > 65535) throw InputError(what + ": corrupt data (palette value)");
    palette.push_back(static_cast<std::uint16_t>(value));
  }
  max_rank = static_cast<std::int32_t>(count);
  return palette;
}

/// Encoder side: for each run of invalid then valid pixels in scan order (as RVL), onRun(zeros,
/// valid), then onPixel(residual, bucket) for each valid pixel of the run.
template <class OnRun, class OnPixel>
void scanRanks(const std::vector<std::uint16_t>& raw, const RankImage& ranks, OnRun&& onRun,
               OnPixel&& onPixel) {
  const int w = ranks.width();
  const std::size_t n = raw.size(), stride = ranks.stride();
  std::int32_t last = 0;
  std::size_t i = 0;
  while (i < n) {
    std::size_t zeros = 0, valid = 0;
    while (i + zeros < n && raw[i + zeros] == 0) ++zeros;
    while (i + zeros + valid < n && raw[i + zeros + valid] != 0) ++valid;
    onRun(static_cast<std::uint32_t>(zeros), static_cast<std::uint32_t>(valid));
    i += zeros;
    int u = static_cast<int>(i % static_cast<std::size_t>(w));
    const std::uint16_t* p = ranks.row(static_cast<int>(i / static_cast<std::size_t>(w))) + u;
    const auto s = static_cast<std::ptrdiff_t>(stride);
    for (std::size_t k = 0; k < valid; ++k) {
      const Prediction pr = predict(p[-1], p[-s], p[-s - 1], last);
      onPixel(static_cast<std::int32_t>(*p) - pr.rank, pr.bucket);
      last = *p;
      stepPixel(p, u, w);
    }
    i += valid;
  }
}

/// Decoder side: getRun() → {zeros, valid}, getResidual(bucket) → residual of the next valid
/// pixel; fills `ranks` (zeroed) and checks every run and rank.
template <class GetRun, class GetResidual>
void decodeRanks(RankImage& ranks, std::int32_t max_rank, const std::string& what, GetRun&& getRun,
                 GetResidual&& getResidual) {
  const int w = ranks.width();
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(ranks.height());
  const std::size_t stride = ranks.stride();
  std::int32_t last = 0;
  std::size_t i = 0;
  while (i < n) {
    const std::pair<std::uint32_t, std::uint32_t> run = getRun();
    const std::uint32_t zeros = run.first, valid = run.second;
    if (zeros > n - i || valid > n - i - zeros || (zeros == 0 && valid == 0))
      throw InputError(what + ": corrupt data (bad run)");
    i += zeros;
    int u = static_cast<int>(i % static_cast<std::size_t>(w));
    std::uint16_t* p = ranks.at(i);
    const auto s = static_cast<std::ptrdiff_t>(stride);
    // The left neighbour is the pixel just decoded (kept in a register: reading it back from
    // memory would put a store-to-load round trip on the critical path), except at a row start
    // and at the run start (after invalid pixels).
    std::int32_t left = 0;
    for (std::uint32_t k = 0; k < valid; ++k) {
      const Prediction pr = predict(left, p[-s], p[-s - 1], last);
      const std::int64_t value = static_cast<std::int64_t>(pr.rank) + getResidual(pr.bucket);
      if (value <= 0 || value > max_rank)
        throw InputError(what + ": corrupt data (rank out of range)");
      *p = static_cast<std::uint16_t>(value);
      last = static_cast<std::int32_t>(value);
      stepPixel(p, u, w);
      left = u == 0 ? 0 : last;
    }
    i += valid;
  }
}

/// Ranks → metres through the palette, exactly as dequantize() would from the raw values.
DepthImage ranksToDepth(const RankImage& ranks, const std::vector<std::uint16_t>& palette,
                        double units_per_metre) {
  DepthImage out(ranks.width(), ranks.height());
  const float scale = static_cast<float>(1.0 / units_per_metre);
  std::vector<float> metres(palette.size());
  for (std::size_t k = 0; k < palette.size(); ++k)
    metres[k] = static_cast<float>(palette[k]) * scale;
  for (int v = 0; v < ranks.height(); ++v) {
    const std::uint16_t* in = ranks.row(v);
    float* o = out.row(v);
    if (palette.empty())
      for (int u = 0; u < ranks.width(); ++u) o[u] = static_cast<float>(in[u]) * scale;
    else
      for (int u = 0; u < ranks.width(); ++u) o[u] = metres[in[u]];
  }
  return out;
}

/// palette_zstd's body before zstd: u32 palette count, u32 palette bytes, u32 run bytes, the
/// palette, the runs (varints), the residuals (one byte each, 255 + varint when larger).
std::vector<std::uint8_t> paletteBody(const std::vector<std::uint16_t>& raw, int width,
                                      int height) {
  RankImage ranks(width, height, false);
  const PaletteHeader palette = rankValues(raw, ranks);
  std::vector<std::uint8_t> runs, residuals;
  residuals.reserve(raw.size());
  scanRanks(
      raw, ranks,
      [&](std::uint32_t zeros, std::uint32_t valid) {
        putVarint(runs, zeros);
        putVarint(runs, valid);
      },
      [&](std::int32_t r, int) {
        const std::uint32_t z = zigzag(r);
        if (z < 255) {
          residuals.push_back(static_cast<std::uint8_t>(z));
        } else {
          residuals.push_back(255);
          putVarint(residuals, z);
        }
      });
  std::vector<std::uint8_t> body;
  body.reserve(12 + palette.varints.size() + runs.size() + residuals.size());
  putU32(body, palette.count);
  putU32(body, static_cast<std::uint32_t>(palette.varints.size()));
  putU32(body, static_cast<std::uint32_t>(runs.size()));
  body.insert(body.end(), palette.varints.begin(), palette.varints.end());
  body.insert(body.end(), runs.begin(), runs.end());
  body.insert(body.end(), residuals.begin(), residuals.end());
  return body;
}

DepthImage paletteDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                         double units_per_metre) {
  const std::string what = "keyframe depth (palette_zstd)";
  ByteReader in(data, size, what);
  const std::uint32_t count = in.u32();
  const std::uint32_t palette_bytes = in.u32();
  const std::uint32_t runs_bytes = in.u32();
  std::int32_t max_rank = 0;
  const auto palette = readPalette(count, in.sub(palette_bytes), what, max_rank);
  ByteReader runs = in.sub(runs_bytes);
  RankImage ranks(width, height, true);
  decodeRanks(
      ranks, max_rank, what,
      [&] {
        const std::uint32_t zeros = runs.varint();
        return std::make_pair(zeros, runs.varint());
      },
      [&](int) {
        std::uint32_t z = in.byte();
        if (z == 255) z = in.varint();
        return unzigzag(z);
      });
  return ranksToDepth(ranks, palette, units_per_metre);
}

// palette_rc: the same palette ranks and median prediction as palette_zstd, but the residuals go
// through an adaptive binary range coder (the LZMA bit coder) instead of zstd. Most residuals are
// 0 (about 1.2 bits of information each), below the 1 bit per symbol that zstd's Huffman stage
// can reach; arithmetic coding with a small context (local gradient, previous residual) gets
// under the order-0 entropy.
class RangeEncoder {
 public:
  explicit RangeEncoder(std::vector<std::uint8_t>& out) : out_(out) {}
  void bit(std::uint16_t& prob, std::uint32_t b) {
    const std::uint32_t bound = (range_ >> 11) * prob;
    if (b == 0) {
      range_ = bound;
      prob = static_cast<std::uint16_t>(prob + ((2048u - prob) >> 5));
    } else {
      low_ += bound;
      range_ -= bound;
      prob = static_cast<std::uint16_t>(prob - (prob >> 5));
    }
    while (range_ < (1u << 24)) {
      range_ <<= 8;
      shiftLow();
    }
  }
  void finish() {
    for (int i = 0; i < 5; ++i) shiftLow();
  }

 private:
  void shiftLow() {
    if (static_cast<std::uint32_t>(low_) < 0xff000000u || (low_ >> 32) != 0) {
      const auto carry = static_cast<std::uint8_t>(low_ >> 32);
      std::uint8_t temp = cache_;
      do {
        out_.push_back(static_cast<std::uint8_t>(temp + carry));
        temp = 0xff;
      } while (--cache_size_ != 0);
      cache_ = static_cast<std::uint8_t>(low_ >> 24);
    }
    ++cache_size_;
    low_ = (low_ & 0x00ffffffu) << 8;
  }
  std::vector<std::uint8_t>& out_;
  std::uint64_t low_ = 0;
  std::uint32_t range_ = 0xffffffffu;
  std::uint8_t cache_ = 0;
  std::uint64_t cache_size_ = 1;
};

class RangeDecoder {
 public:
  RangeDecoder(const std::uint8_t* data, std::size_t size) : p_(data), end_(data + size) {
    for (int i = 0; i < 5; ++i) code_ = (code_ << 8) | next();
  }
  std::uint32_t bit(std::uint16_t& prob) {
    const std::uint32_t bound = (range_ >> 11) * prob;
    std::uint32_t b;
    if (code_ < bound) {
      range_ = bound;
      prob = static_cast<std::uint16_t>(prob + ((2048u - prob) >> 5));
      b = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      prob = static_cast<std::uint16_t>(prob - (prob >> 5));
      b = 1;
    }
    while (range_ < (1u << 24)) {
      range_ <<= 8;
      code_ = (code_ << 8) | next();
    }
    return b;
  }

 private:
  std::uint32_t next() {
    if (p_ < end_) return *p_++;
    // The encoder's flush leaves 4 bytes beyond the last decision; reading further means the
    // stream was cut.
    if (++overrun_ > 8) throw InputError("keyframe depth (palette_rc): truncated data");
    return 0;
  }
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  std::uint32_t code_ = 0;
  std::uint32_t range_ = 0xffffffffu;
  int overrun_ = 0;
};

/// Adaptive probabilities of the palette_rc model.
struct RankModel {
  static constexpr int kUnary = 14;     // residuals below this are coded in unary
  static constexpr int kContexts = 16;  // 8 gradient buckets x (previous residual zero or not)
  std::uint16_t unary[kContexts][kUnary];
  std::uint16_t escape_bits[32];  // Elias-gamma length of the escaped part
  std::uint16_t escape_value[32];
  std::uint16_t run_bits[2][32];  // run lengths (zeros / valid), Elias-gamma
  std::uint16_t run_value[2][32];
  RankModel() {
    std::fill_n(&unary[0][0], kContexts * kUnary, std::uint16_t{1024});
    std::fill_n(escape_bits, 32, std::uint16_t{1024});
    std::fill_n(escape_value, 32, std::uint16_t{1024});
    std::fill_n(&run_bits[0][0], 64, std::uint16_t{1024});
    std::fill_n(&run_value[0][0], 64, std::uint16_t{1024});
  }
};

// Elias-gamma numbers >= 1 with adaptive bits.
void putGamma(RangeEncoder& rc, std::uint16_t* bits_prob, std::uint16_t* value_prob,
              std::uint32_t v) {
  int nbits = 0;
  while ((v >> (nbits + 1)) != 0) ++nbits;
  for (int k = 0; k < nbits; ++k) rc.bit(bits_prob[k], 1);
  rc.bit(bits_prob[nbits], 0);
  for (int k = nbits - 1; k >= 0; --k) rc.bit(value_prob[k], (v >> k) & 1u);
}

std::uint32_t getGamma(RangeDecoder& rc, std::uint16_t* bits_prob, std::uint16_t* value_prob) {
  int nbits = 0;
  while (rc.bit(bits_prob[nbits]) != 0)
    if (++nbits > 30) throw InputError("keyframe depth (palette_rc): corrupt data (number)");
  std::uint32_t v = 1;
  for (int k = nbits - 1; k >= 0; --k) v = (v << 1) | rc.bit(value_prob[k]);
  return v;
}

/// The palette (as in palette_zstd, bytes) then the range-coded runs and residuals.
std::vector<std::uint8_t> paletteRcEncode(const std::vector<std::uint16_t>& raw, int width,
                                          int height) {
  RankImage ranks(width, height, false);
  const PaletteHeader palette = rankValues(raw, ranks);
  std::vector<std::uint8_t> out;
  putU32(out, palette.count);
  putU32(out, static_cast<std::uint32_t>(palette.varints.size()));
  out.insert(out.end(), palette.varints.begin(), palette.varints.end());
  RankModel model;
  RangeEncoder rc(out);
  bool previous_nonzero = false;
  scanRanks(
      raw, ranks,
      [&](std::uint32_t zeros, std::uint32_t valid) {
        putGamma(rc, model.run_bits[0], model.run_value[0], zeros + 1);
        putGamma(rc, model.run_bits[1], model.run_value[1], valid + 1);
      },
      [&](std::int32_t r, int bucket) {
        const std::uint32_t z = zigzag(r);
        std::uint16_t* p = model.unary[bucket * 2 + (previous_nonzero ? 1 : 0)];
        const std::uint32_t head = std::min<std::uint32_t>(z, RankModel::kUnary);
        for (std::uint32_t b = 0; b < head; ++b) rc.bit(p[b], 1);
        if (z < RankModel::kUnary)
          rc.bit(p[z], 0);
        else
          putGamma(rc, model.escape_bits, model.escape_value, z - RankModel::kUnary + 1);
        previous_nonzero = z != 0;
      });
  rc.finish();
  return out;
}

DepthImage paletteRcDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                           double units_per_metre) {
  const std::string what = "keyframe depth (palette_rc)";
  ByteReader in(data, size, what);
  const std::uint32_t count = in.u32();
  const std::uint32_t palette_bytes = in.u32();
  std::int32_t max_rank = 0;
  const auto palette = readPalette(count, in.sub(palette_bytes), what, max_rank);
  RangeDecoder rc(in.position(), in.remaining());
  RankModel model;
  bool previous_nonzero = false;
  RankImage ranks(width, height, true);
  decodeRanks(
      ranks, max_rank, what,
      [&] {
        const std::uint32_t zeros = getGamma(rc, model.run_bits[0], model.run_value[0]) - 1;
        return std::make_pair(zeros, getGamma(rc, model.run_bits[1], model.run_value[1]) - 1);
      },
      [&](int bucket) {
        std::uint16_t* p = model.unary[bucket * 2 + (previous_nonzero ? 1 : 0)];
        std::uint32_t z = 0;
        while (z < RankModel::kUnary && rc.bit(p[z]) != 0) ++z;
        if (z == RankModel::kUnary)
          z = getGamma(rc, model.escape_bits, model.escape_value) + RankModel::kUnary - 1;
        previous_nonzero = z != 0;
        return unzigzag(z);
      });
  return ranksToDepth(ranks, palette, units_per_metre);
}

// palette_rans: palette ranks and median prediction again, entropy-coded by rANS (J. Duda 2013;
// the byte-wise variant of F. Giesen's rans_byte) with static per-context frequency tables sent
// in the stream. One table lookup and one multiply per residual when decoding, instead of one
// adaptive binary decision per unary bit (palette_rc): close to palette_rc's size at a fraction
// of its time.
constexpr std::uint32_t kRansScaleBits = 12;
constexpr std::uint32_t kRansTotal = 1u << kRansScaleBits;
constexpr std::uint32_t kRansLow = 1u << 23;
constexpr int kRansResidualContexts = RankModel::kContexts;  // gradient x previous residual
constexpr int kRansZerosRun = kRansResidualContexts;         // varint bytes of run lengths
constexpr int kRansValidRun = kRansResidualContexts + 1;
constexpr int kRansEscape = kRansResidualContexts + 2;  // varint bytes of large residuals
constexpr int kRansContexts = kRansResidualContexts + 3;

struct RansTable {
  std::uint16_t freq[256] = {};
  std::uint16_t start[256] = {};
};

/// Counts → frequencies summing to kRansTotal, every seen symbol at least 1.
void normalize(const std::uint32_t* count, RansTable& t) {
  std::uint64_t total = 0;
  for (int s = 0; s < 256; ++s) total += count[s];
  if (total == 0) return;
  std::uint32_t sum = 0;
  int largest = 0;
  for (int s = 0; s < 256; ++s) {
    if (count[s] == 0) continue;
    t.freq[s] =
        static_cast<std::uint16_t>(std::max<std::uint64_t>(1, count[s] * kRansTotal / total));
    sum += t.freq[s];
    if (count[s] > count[largest]) largest = s;
  }
  // Rounding leaves the sum off by a little; the most frequent symbol absorbs it. If it cannot
  // (many symbols forced to 1), take from the others in turn.
  while (sum != kRansTotal) {
    if (sum < kRansTotal) {
      t.freq[largest] = static_cast<std::uint16_t>(t.freq[largest] + (kRansTotal - sum));
      sum = kRansTotal;
    } else {
      for (int s = 0; s < 256 && sum > kRansTotal; ++s)
        if (t.freq[s] > 1) {
          const std::uint32_t take = std::min<std::uint32_t>(t.freq[s] - 1, sum - kRansTotal);
          t.freq[s] = static_cast<std::uint16_t>(t.freq[s] - take);
          sum -= take;
        }
    }
  }
  std::uint32_t start = 0;
  for (int s = 0; s < 256; ++s) {
    t.start[s] = static_cast<std::uint16_t>(start);
    start += t.freq[s];
  }
}

/// The symbols of one image in decoding order, each as context × 256 + symbol. At most
/// 6 symbols per pixel (a residual and its 5-byte escape) plus 10 per run (two 5-byte lengths):
/// the buffer is allocated for that, uninitialised, and only the part written is touched.
struct RansSymbols {
  explicit RansSymbols(std::size_t pixels)
      : begin(new std::uint16_t[16 * pixels + 32]), end(begin.get()) {}
  std::unique_ptr<std::uint16_t[]> begin;
  std::uint16_t* end;
  std::size_t size() const { return static_cast<std::size_t>(end - begin.get()); }
};
inline void putSymbol(std::uint16_t*& out, int ctx, std::uint32_t sym) {
  *out++ = static_cast<std::uint16_t>(ctx * 256 + static_cast<int>(sym));
}
inline void putSymbolVarint(std::uint16_t*& out, int ctx, std::uint32_t v) {
  while (v >= 0x80u) {
    putSymbol(out, ctx, (v & 0x7fu) | 0x80u);
    v >>= 7;
  }
  putSymbol(out, ctx, v);
}

/// Symbol counts per context, in four interleaved histograms (consecutive equal symbols would
/// otherwise wait for each other's increment).
std::vector<std::uint32_t> countSymbols(const std::uint16_t* coded, std::size_t n) {
  std::vector<std::uint32_t> h(4 * kRansContexts * 256u, 0);
  const std::size_t stride = kRansContexts * 256u;
  std::size_t k = 0;
  for (; k + 4 <= n; k += 4) {
    ++h[coded[k]];
    ++h[stride + coded[k + 1]];
    ++h[2 * stride + coded[k + 2]];
    ++h[3 * stride + coded[k + 3]];
  }
  for (; k < n; ++k) ++h[coded[k]];
  for (std::size_t c = 0; c < stride; ++c)
    h[c] += h[stride + c] + h[2 * stride + c] + h[3 * stride + c];
  h.resize(stride);
  return h;
}

std::vector<std::uint8_t> paletteRansEncode(const std::vector<std::uint16_t>& raw, int width,
                                            int height) {
  RankImage ranks(width, height, false);
  const PaletteHeader palette = rankValues(raw, ranks);
  std::vector<std::uint8_t> out;
  putU32(out, palette.count);
  putU32(out, static_cast<std::uint32_t>(palette.varints.size()));
  out.insert(out.end(), palette.varints.begin(), palette.varints.end());

  RansSymbols syms(raw.size());
  std::uint16_t* out_sym = syms.end;
  bool previous_nonzero = false;
  scanRanks(
      raw, ranks,
      [&](std::uint32_t zeros, std::uint32_t valid) {
        putSymbolVarint(out_sym, kRansZerosRun, zeros);
        putSymbolVarint(out_sym, kRansValidRun, valid);
      },
      [&](std::int32_t r, int bucket) {
        const std::uint32_t z = zigzag(r);
        const int ctx = bucket * 2 + (previous_nonzero ? 1 : 0);
        if (z < 255) {
          putSymbol(out_sym, ctx, z);
        } else {
          putSymbol(out_sym, ctx, 255);
          putSymbolVarint(out_sym, kRansEscape, z - 255);
        }
        previous_nonzero = z != 0;
      });
  syms.end = out_sym;
  const std::vector<std::uint32_t> counts = countSymbols(syms.begin.get(), syms.size());

  // Tables: per context the number of symbols, then (symbol, frequency) pairs.
  std::vector<RansTable> tables(kRansContexts);
  for (int c = 0; c < kRansContexts; ++c) {
    normalize(&counts[c * 256u], tables[c]);
    std::uint32_t used = 0;
    for (int s = 0; s < 256; ++s) used += tables[c].freq[s] != 0;
    putVarint(out, used);
    for (int s = 0; s < 256; ++s)
      if (tables[c].freq[s] != 0) {
        out.push_back(static_cast<std::uint8_t>(s));
        putVarint(out, tables[c].freq[s]);
      }
  }

  // Division-free encoding (Giesen's rans_byte): x / f as a multiply by a rounded reciprocal
  // and a shift, exact for all x < 2^31.
  struct EncSymbol {
    std::uint32_t x_max, rcp_freq, bias, cmpl_freq, rcp_shift;
  };
  std::vector<EncSymbol> enc(kRansContexts * 256u);
  for (int c = 0; c < kRansContexts; ++c)
    for (int sym = 0; sym < 256; ++sym) {
      const std::uint32_t f = tables[c].freq[sym];
      if (f == 0) continue;
      EncSymbol& e = enc[c * 256u + sym];
      e.x_max = ((kRansLow >> kRansScaleBits) << 8) * f;
      e.cmpl_freq = kRansTotal - f;
      if (f < 2) {
        e.rcp_freq = ~0u;
        e.rcp_shift = 0;
        e.bias = tables[c].start[sym] + kRansTotal - 1;
      } else {
        std::uint32_t shift = 0;
        while (f > (1u << shift)) ++shift;
        e.rcp_freq = static_cast<std::uint32_t>(((1ull << (shift + 31)) + f - 1) / f);
        e.rcp_shift = shift - 1;
        e.bias = tables[c].start[sym];
      }
      e.rcp_shift += 32;
    }
  // rANS codes last-in first-out: encode backwards into a buffer filled from its end.
  // Uninitialised on purpose: only the few tens of kB written are touched (a zero-filled buffer
  // of the worst-case size cost more page faults than the coding itself).
  const std::size_t capacity = syms.size() * 2 + 16;
  const std::unique_ptr<std::uint8_t[]> stream(new std::uint8_t[capacity]);
  std::uint8_t* const end = stream.get() + capacity;
  std::uint8_t* p = end;
  std::uint32_t x = kRansLow;
  for (const std::uint16_t* k = syms.end; k-- != syms.begin.get();) {
    const EncSymbol& e = enc[*k];
    while (x >= e.x_max) {
      *--p = static_cast<std::uint8_t>(x);
      x >>= 8;
    }
    const auto q =
        static_cast<std::uint32_t>((static_cast<std::uint64_t>(x) * e.rcp_freq) >> e.rcp_shift);
    x += e.bias + q * e.cmpl_freq;
  }
  for (int b = 0; b < 4; ++b) {  // the final state, most significant byte first
    *--p = static_cast<std::uint8_t>(x);
    x >>= 8;
  }
  out.insert(out.end(), p, end);
  return out;
}

class RansDecoder {
 public:
  RansDecoder(const std::vector<RansTable>& tables, const std::uint8_t* data, std::size_t size)
      : tables_(tables), p_(data), end_(data + size), lookup_(tables.size() * kRansTotal) {
    for (std::size_t c = 0; c < tables.size(); ++c)
      for (int s = 0; s < 256; ++s)
        std::fill_n(
            lookup_.begin() + static_cast<std::ptrdiff_t>(c * kRansTotal + tables[c].start[s]),
            tables[c].freq[s], static_cast<std::uint8_t>(s));
    for (int b = 0; b < 4; ++b) x_ = (x_ << 8) | next();
  }
  std::uint32_t get(int ctx) {
    const RansTable& t = tables_[static_cast<std::size_t>(ctx)];
    const std::uint32_t slot = x_ & (kRansTotal - 1);
    const std::uint8_t s = lookup_[static_cast<std::size_t>(ctx) * kRansTotal + slot];
    if (t.freq[s] == 0) throw InputError("keyframe depth (palette_rans): corrupt data (symbol)");
    x_ = t.freq[s] * (x_ >> kRansScaleBits) + slot - t.start[s];
    while (x_ < kRansLow) x_ = (x_ << 8) | next();
    return s;
  }
  std::uint32_t varint(int ctx) {
    std::uint32_t v = 0;
    for (int shift = 0; shift <= 28; shift += 7) {
      const std::uint32_t b = get(ctx);
      v |= (b & 0x7fu) << shift;
      if (!(b & 0x80u)) return v;
    }
    throw InputError("keyframe depth (palette_rans): corrupt data (varint too long)");
  }

 private:
  std::uint32_t next() {
    if (p_ >= end_) throw InputError("keyframe depth (palette_rans): truncated data");
    return *p_++;
  }
  const std::vector<RansTable>& tables_;
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  std::vector<std::uint8_t> lookup_;
  std::uint32_t x_ = 0;
};

DepthImage paletteRansDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                             double units_per_metre) {
  const std::string what = "keyframe depth (palette_rans)";
  ByteReader in(data, size, what);
  const std::uint32_t count = in.u32();
  const std::uint32_t palette_bytes = in.u32();
  std::int32_t max_rank = 0;
  const auto palette = readPalette(count, in.sub(palette_bytes), what, max_rank);
  std::vector<RansTable> tables(kRansContexts);
  for (auto& t : tables) {
    const std::uint32_t used = in.varint();
    if (used > 256) throw InputError(what + ": corrupt data (table)");
    std::uint32_t sum = 0;
    for (std::uint32_t k = 0; k < used; ++k) {
      const std::uint32_t s = in.byte();
      const std::uint32_t f = in.varint();
      if (f == 0 || f > kRansTotal || t.freq[s] != 0)
        throw InputError(what + ": corrupt data (table)");
      t.freq[s] = static_cast<std::uint16_t>(f);
      sum += f;
    }
    if (used != 0 && sum != kRansTotal) throw InputError(what + ": corrupt data (table sum)");
    std::uint32_t start = 0;
    for (int s = 0; s < 256; ++s) {
      t.start[s] = static_cast<std::uint16_t>(start);
      start += t.freq[s];
    }
  }
  RansDecoder rans(tables, in.position(), in.remaining());
  bool previous_nonzero = false;
  RankImage ranks(width, height, true);
  decodeRanks(
      ranks, max_rank, what,
      [&] {
        const std::uint32_t zeros = rans.varint(kRansZerosRun);
        return std::make_pair(zeros, rans.varint(kRansValidRun));
      },
      [&](int bucket) {
        std::uint32_t z = rans.get(bucket * 2 + (previous_nonzero ? 1 : 0));
        if (z == 255) z = 255 + rans.varint(kRansEscape);
        previous_nonzero = z != 0;
        return unzigzag(z);
      });
  return ranksToDepth(ranks, palette, units_per_metre);
}

const char* magicOf(const std::string& codec) {
  if (codec == "rvl") return "MFR1";
  if (codec == "zstd") return "MFZ1";
  if (codec == "palette_zstd") return "MFP1";
  if (codec == "palette_rc") return "MFA1";
  if (codec == "palette_rans") return "MFN1";
  if (codec == "palette_rans4") return "MFN4";
  if (codec == "palette_rans8") return "MFN8";
  return "MFX1";  // rvl_zstd
}

void encodeContainerInto(const std::vector<std::uint16_t>& raw, int width, int height,
                         const std::string& codec, std::vector<std::uint8_t>& out) {
  const bool palette = codec.rfind("palette_", 0) == 0;
  const std::uint16_t divisor = palette ? 1 : commonDivisor(raw);
  out.clear();
  out.insert(out.end(), magicOf(codec), magicOf(codec) + 4);
  putU16(out, divisor);
  putU32(out, static_cast<std::uint32_t>(raw.size()));
  if (codec == "rvl") {
    rvlEncode(raw, divisor, out);
    return;
  }
  if (codec == "palette_rans8") {
    detail::rans8Encode(raw.data(), width, height, out);
    return;
  }
  if (codec == "palette_rans4") {
    detail::rans4Encode(raw.data(), width, height, out);
    return;
  }
  if (codec == "palette_rans") {
    const auto body = paletteRansEncode(raw, width, height);
    out.insert(out.end(), body.begin(), body.end());
    return;
  }
  if (codec == "palette_rc") {
    const auto body = paletteRcEncode(raw, width, height);
    out.insert(out.end(), body.begin(), body.end());
    return;
  }
#ifdef MAPFUSE_HAVE_ZSTD
  std::vector<std::uint8_t> body;
  if (codec == "zstd") {
    // Horizontal differences of the divided values, low and high byte planes apart: zstd's
    // matcher sees long runs of small numbers instead of interleaved noise.
    const std::size_t n = raw.size();
    body.resize(2 * n);
    std::uint16_t previous = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = static_cast<std::uint16_t>(raw[i] / divisor);
      const auto d = static_cast<std::uint16_t>(v - previous);
      previous = v;
      body[i] = static_cast<std::uint8_t>(d);
      body[n + i] = static_cast<std::uint8_t>(d >> 8);
    }
  } else {
    if (codec == "palette_zstd")
      body = paletteBody(raw, width, height);
    else
      rvlEncode(raw, divisor, body);
    putU32(out, static_cast<std::uint32_t>(body.size()));
  }
  const auto z = zstdCompress(body.data(), body.size());
  out.insert(out.end(), z.begin(), z.end());
#endif
}

/// The container in a buffer kept per thread, then copied at its exact size: the buffer's
/// capacity (a raw image's worth) is neither allocated per call nor carried by the keyframe.
std::vector<std::uint8_t> encodeContainer(const std::vector<std::uint16_t>& raw, int width,
                                          int height, const std::string& codec) {
  thread_local std::vector<std::uint8_t> buffer;
  encodeContainerInto(raw, width, height, codec, buffer);
  return std::vector<std::uint8_t>(buffer.begin(), buffer.end());
}

/// Checks our container's header (magic, divisor, pixel count); returns the divisor.
std::uint16_t checkContainer(const std::uint8_t* data, std::size_t size, const std::string& codec,
                             std::size_t pixels) {
  const std::string what = "keyframe depth (" + codec + ")";
  if (size < kContainerHeader) throw InputError(what + ": truncated data (no header)");
  if (std::memcmp(data, magicOf(codec), 4) != 0)
    throw InputError(what + ": corrupt data (wrong magic)");
  const auto divisor = static_cast<std::uint16_t>(getU16(data + 4));
  const std::uint32_t count = getU32(data + 6);
  if (divisor == 0) throw InputError(what + ": corrupt data (divisor 0)");
  if (count != pixels)
    throw InputError(what + ": " + std::to_string(count) + " pixels, expected " +
                     std::to_string(pixels));
  return divisor;
}

#ifdef MAPFUSE_HAVE_ZSTD
/// The zstd frame of rvl_zstd / palette_zstd: u32 inner size, then the frame.
std::vector<std::uint8_t> unzstdBody(const std::uint8_t* body, std::size_t body_size,
                                     const std::string& codec, std::size_t pixels) {
  const std::string what = "keyframe depth (" + codec + ")";
  if (body_size < 4) throw InputError(what + ": truncated data (no length)");
  const std::uint32_t inner_size = getU32(body);
  if (inner_size > 8 * pixels + 65536) throw InputError(what + ": corrupt data (length)");
  std::vector<std::uint8_t> inner(inner_size);
  zstdDecompress(body + 4, body_size - 4, inner.data(), inner.size(), codec.c_str());
  return inner;
}
#endif

/// The palette codecs decode straight to metres (no 16-bit image in between).
DepthImage decodePaletteContainer(const std::uint8_t* data, std::size_t size,
                                  const std::string& codec, int width, int height,
                                  double units_per_metre) {
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  checkContainer(data, size, codec, pixels);
  const std::uint8_t* body = data + kContainerHeader;
  const std::size_t body_size = size - kContainerHeader;
  if (codec == "palette_rans8")
    return detail::rans8Decode(body, body_size, width, height, units_per_metre);
  if (codec == "palette_rans4")
    return detail::rans4Decode(body, body_size, width, height, units_per_metre);
  if (codec == "palette_rans")
    return paletteRansDecode(body, body_size, width, height, units_per_metre);
  if (codec == "palette_rc")
    return paletteRcDecode(body, body_size, width, height, units_per_metre);
#ifdef MAPFUSE_HAVE_ZSTD
  const auto inner = unzstdBody(body, body_size, codec, pixels);
  return paletteDecode(inner.data(), inner.size(), width, height, units_per_metre);
#else
  throw InputError("keyframe depth: codec '" + codec + "' is not in this build");
#endif
}

void decodeContainer(const std::uint8_t* data, std::size_t size, const std::string& codec,
                     std::vector<std::uint16_t>& raw) {
  const std::string what = "keyframe depth (" + codec + ")";
  const std::uint16_t divisor = checkContainer(data, size, codec, raw.size());
  const std::uint8_t* body = data + kContainerHeader;
  std::size_t body_size = size - kContainerHeader;
  if (codec == "rvl") {
    rvlDecode(body, body_size, divisor, raw);
    return;
  }
#ifdef MAPFUSE_HAVE_ZSTD
  if (codec == "zstd") {
    const std::size_t n = raw.size();
    std::vector<std::uint8_t> planes(2 * n);
    zstdDecompress(body, body_size, planes.data(), planes.size(), "zstd");
    std::uint16_t previous = 0;
    for (std::size_t i = 0; i < n; ++i) {
      previous = static_cast<std::uint16_t>(previous + (planes[i] | planes[n + i] << 8));
      const std::uint32_t value = static_cast<std::uint32_t>(previous) * divisor;
      if (value > 65535) throw InputError(what + ": corrupt data (value out of range)");
      raw[i] = static_cast<std::uint16_t>(value);
    }
    return;
  }
  const auto inner = unzstdBody(body, body_size, codec, raw.size());
  rvlDecode(inner.data(), inner.size(), divisor, raw);
#endif
}

}  // namespace

std::vector<std::uint8_t> encodeDepth(const DepthImage& depth, const std::string& codec,
                                      double units_per_metre) {
  if (!knownDepthCodec(codec)) throw InputError("unknown depth codec '" + codec + "'");
  thread_local std::vector<std::uint16_t> raw;  // kept per thread (see the rANS4 scratch)
  quantize(depth, units_per_metre, raw);
  if (codec != "png") return encodeContainer(raw, depth.width(), depth.height(), codec);
  const cv::Mat m(depth.height(), depth.width(), CV_16UC1, const_cast<std::uint16_t*>(raw.data()));
  return encodeMat(m, ".png", {cv::IMWRITE_PNG_COMPRESSION, 1}, "depth");
}

DepthImage decodeDepth(const std::uint8_t* data, std::size_t size, const std::string& codec,
                       int width, int height, double units_per_metre) {
  if (!knownDepthCodec(codec)) throw InputError("unknown depth codec '" + codec + "'");
  // Bounded before anything is allocated: a corrupt or hostile keyframe must not make us reserve
  // gigabytes (fuzz finding keyframe_codec/huge-size-17s). 16 Mpixel is far above any RGB-D sensor.
  if (width <= 0 || height <= 0 || static_cast<long long>(width) * height > kMaxPixels)
    throw InputError("keyframe depth: bad size " + std::to_string(width) + "x" +
                     std::to_string(height));
  if (!(units_per_metre > 0.0))
    throw InputError("keyframe depth: units per metre must be positive");
  if (size == 0 || data == nullptr) throw InputError("keyframe depth (" + codec + "): no data");
  if (codec != "png") {
    // The container states its pixel count: check it, and that the data could plausibly hold
    // that many pixels, before allocating the image.
    if (size < kContainerHeader) throw InputError("keyframe depth (" + codec + "): truncated data");
    if (getU32(data + 6) != static_cast<std::uint32_t>(width) * static_cast<std::uint32_t>(height))
      throw InputError("keyframe depth (" + codec + "): " + std::to_string(getU32(data + 6)) +
                       " pixels, expected " + std::to_string(width) + "x" + std::to_string(height));
    if (codec.rfind("palette_", 0) == 0)
      return decodePaletteContainer(data, size, codec, width, height, units_per_metre);
    std::vector<std::uint16_t> raw(static_cast<std::size_t>(width) * height);
    decodeContainer(data, size, codec, raw);
    return dequantize(raw.data(), width, height, units_per_metre);
  }
  const cv::Mat m = decodeMat(data, size, cv::IMREAD_UNCHANGED, "depth", width, height);
  if (m.type() != CV_16UC1) throw InputError("keyframe depth: not a 16-bit single-channel image");
  if (m.cols != width || m.rows != height)
    throw InputError("keyframe depth: " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     " image, expected " + std::to_string(width) + "x" + std::to_string(height));
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  return dequantize(c.ptr<std::uint16_t>(0), width, height, units_per_metre);
}

EncodedKeyframe encodeKeyframe(const Keyframe& keyframe, const KeyframeCodecOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw InputError("keyframe codec: " + why);
  const Frame& f = keyframe.frame;
  EncodedKeyframe e;
  e.robot_id = keyframe.robot_id;
  e.index = keyframe.index;
  e.sequence = f.sequence;
  e.timestamp_s = f.timestamp_s;
  e.intrinsics = f.intrinsics;
  e.color_intrinsics = f.color_intrinsics;
  e.T_world_camera_gt = f.T_world_camera_gt;
  e.depth_codec = options.depth_codec;
  e.depth_units_per_metre = options.depth_units_per_metre;
  e.depth_width = f.depth.width();
  e.depth_height = f.depth.height();
  const bool has_depth = !f.depth.empty();
  const bool has_color = !f.color.empty() && options.color_codec != "none";
  auto color = [&] {
    if (!has_color) return;
    e.color_codec = options.color_codec;
    if (options.color_codec == "jpeg") {  // libjpeg from our RGB directly: no BGR copy
      e.color = detail::encodeJpegRgb(f.color.data(), f.color.width(), f.color.height(),
                                      options.jpeg_quality);
      return;
    }
    cv::Mat bgr(f.color.height(), f.color.width(), CV_8UC3);
    swapRedBlue(f.color.data(), bgr.ptr<std::uint8_t>(0), f.color.width(), f.color.height());
    e.color = encodeMat(bgr, ".png", {cv::IMWRITE_PNG_COMPRESSION, 1}, "colour");
  };
  auto depth = [&] {
    if (has_depth)
      e.depth = encodeDepth(f.depth, options.depth_codec, options.depth_units_per_metre);
  };
  runBoth(options.threads >= 2 && has_depth && has_color, color, depth);
  return e;
}

Keyframe decodeKeyframe(const EncodedKeyframe& e, int threads) {
  if (const std::string why = e.intrinsics.validate(); !why.empty())
    throw InputError("keyframe r" + std::to_string(e.robot_id) + ":" + std::to_string(e.index) +
                     ": " + why);
  if (!(e.depth_units_per_metre > 0.0))
    throw InputError("keyframe: depth_units_per_metre must be positive");
  Keyframe kf;
  kf.robot_id = e.robot_id;
  kf.index = e.index;
  Frame& f = kf.frame;
  f.robot_id = e.robot_id;
  f.sequence = e.sequence;
  f.timestamp_s = e.timestamp_s;
  f.intrinsics = e.intrinsics;
  f.color_intrinsics = e.color_intrinsics;
  f.T_world_camera_gt = e.T_world_camera_gt;
  f.source = "keyframe r" + std::to_string(e.robot_id) + ":" + std::to_string(e.index);
  if (!e.depth.empty() &&
      (e.depth_width != e.intrinsics.width || e.depth_height != e.intrinsics.height))
    throw InputError(f.source + ": depth size disagrees with the intrinsics");
  if (!e.color.empty() && e.color_codec != "jpeg" && e.color_codec != "png")
    throw InputError(f.source + ": unknown colour codec '" + e.color_codec + "'");
  auto color = [&] {
    if (e.color.empty()) return;
    if (e.color_codec == "jpeg") {  // libjpeg into our RGB image directly
      if (detail::encodedImageSize(e.color.data(), e.color.size()).kind !=
          detail::EncodedSize::kRead)
        throw InputError("keyframe colour: not a PNG or JPEG image");
      f.color = detail::decodeJpegRgb(e.color.data(), e.color.size(), kMaxPixels, "colour");
      return;
    }
    const cv::Mat bgr = decodeMat(e.color.data(), e.color.size(), cv::IMREAD_COLOR, "colour");
    const cv::Mat packed = bgr.isContinuous() ? bgr : bgr.clone();
    f.color = ColorImage(packed.cols, packed.rows);
    swapRedBlue(packed.ptr<std::uint8_t>(0), f.color.data(), packed.cols, packed.rows);
  };
  auto depth = [&] {
    if (e.depth.empty()) return;
    f.depth = decodeDepth(e.depth.data(), e.depth.size(), e.depth_codec, e.depth_width,
                          e.depth_height, e.depth_units_per_metre);
  };
  runBoth(threads >= 2 && !e.depth.empty() && !e.color.empty(), color, depth);
  return kf;
}

}  // namespace mapfuse::io
