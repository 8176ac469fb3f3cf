#include "mapfuse/codec/keyframe_codec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mapfuse/core/error.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::codec {
using io::kMillimetreDepthUnitsPerMetre;
using io::readColorImage;
using io::readDepthImage;
namespace {

/// A depth image like a Kinect's: smooth surfaces at millimetre steps, holes, edges, a few
/// isolated pixels.
DepthImage syntheticDepth(int width, int height, unsigned seed, double units_per_metre) {
  // Steps of one unit at `units_per_metre`, so every codec must be exact.
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-2.0, 2.0);
  std::uniform_int_distribution<int> hole(0, 99);
  DepthImage d(width, height);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      if (hole(rng) < 7 || (u > width / 3 && u < width / 3 + 12)) continue;  // dropouts, a gap
      const double z_m = (u < width / 2 ? 1.2 + 0.0008 * v : 2.5 - 0.0015 * u) + noise(rng) * 1e-3;
      d.at(u, v) = static_cast<float>(std::round(z_m * units_per_metre) / units_per_metre);
    }
  d.at(0, 0) = 6.5f;  // far isolated pixel
  return d;
}

Keyframe syntheticKeyframe(int width, int height) {
  Keyframe kf;
  kf.robot_id = 2;
  kf.index = 7;
  kf.frame.robot_id = 2;
  kf.frame.sequence = 42;
  kf.frame.timestamp_s = 1.25;
  kf.frame.intrinsics = Intrinsics{525.0, 525.0, width / 2.0, height / 2.0, width, height};
  kf.frame.depth = syntheticDepth(width, height, 3, 1000.0);
  kf.frame.color = ColorImage(width, height);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u)
      for (int c = 0; c < 3; ++c)
        kf.frame.color.at(u, v, c) = static_cast<std::uint8_t>((u * (c + 1) + v * 3) & 0xff);
  return kf;
}

void expectSameDepth(const DepthImage& a, const DepthImage& b, double units_per_metre) {
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < a.pixelCount(); ++i) {
    const long ra = std::lround(a.data()[i] * units_per_metre);
    const long rb = std::lround(b.data()[i] * units_per_metre);
    differing += ra != rb;
  }
  EXPECT_EQ(differing, 0u);
}

class EveryDepthCodec : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryDepthCodec, LosslessRoundTrip) {
  for (const double units : {1000.0, 5000.0}) {
    const DepthImage depth = syntheticDepth(64, 48, 11, units);
    const auto bytes = encodeDepth(depth, GetParam(), units);
    const DepthImage back = decodeDepth(bytes.data(), bytes.size(), GetParam(), 64, 48, units);
    expectSameDepth(depth, back, units);
  }
}

TEST_P(EveryDepthCodec, EdgeImages) {
  // All invalid, all valid at the 16-bit maximum, one pixel.
  DepthImage empty(17, 5);
  DepthImage full(17, 5, 65535.0f / 1000.0f);
  DepthImage one(1, 1, 0.5f);
  for (const DepthImage* d : {&empty, &full, &one}) {
    const auto bytes = encodeDepth(*d, GetParam(), 1000.0);
    const DepthImage back =
        decodeDepth(bytes.data(), bytes.size(), GetParam(), d->width(), d->height(), 1000.0);
    expectSameDepth(*d, back, 1000.0);
  }
}

TEST_P(EveryDepthCodec, CorruptAndTruncatedInputThrowInputError) {
  const DepthImage depth = syntheticDepth(64, 48, 5, 1000.0);
  const auto bytes = encodeDepth(depth, GetParam(), 1000.0);
  const std::string codec = GetParam();
  auto decodes = [&](const std::vector<std::uint8_t>& b, int w, int h) {
    try {
      (void)decodeDepth(b.data(), b.size(), codec, w, h, 1000.0);
      return true;
    } catch (const InputError&) {
      return false;
    }
  };
  // Truncations at every length must throw (or, for a prefix that happens to decode, decode to
  // the right size), never crash.
  for (std::size_t n = 0; n < bytes.size(); n += 1 + n / 7) {
    std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_FALSE(decodes(cut, 64, 48)) << codec << " truncated to " << n;
  }
  // Random byte flips: either InputError or a decoded image; the test is that nothing crashes.
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    auto bad = bytes;
    for (int k = 0; k < 4; ++k)
      bad[rng() % bad.size()] ^= static_cast<std::uint8_t>(1 + rng() % 255);
    (void)decodes(bad, 64, 48);
  }
  EXPECT_FALSE(decodes(bytes, 65, 48)) << "wrong size accepted";
  std::vector<std::uint8_t> garbage(300);
  for (auto& b : garbage) b = static_cast<std::uint8_t>(rng());
  EXPECT_FALSE(decodes(garbage, 64, 48));
}

INSTANTIATE_TEST_SUITE_P(AllCodecs, EveryDepthCodec, ::testing::ValuesIn(depthCodecs()),
                         [](const auto& info) { return info.param; });

TEST(KeyframeCodec, DefaultsPinned) {
  // Chosen by `mapfuse bench codec` on 7-Scenes (docs/distributed.md); change both together.
  const KeyframeCodecOptions o;
  EXPECT_EQ(o.validate(), "");
  EXPECT_EQ(o.depth_codec, "palette_rans8");
  EXPECT_EQ(o.color_codec, "jpeg");
  EXPECT_EQ(o.jpeg_quality, 80);
}

TEST(KeyframeCodec, KeyframeRoundTripKeepsEverything) {
  Keyframe kf = syntheticKeyframe(80, 60);
  kf.frame.T_world_camera_gt = Eigen::Isometry3d(Eigen::Translation3d(1, 2, 3));
  for (const auto& codec : depthCodecs()) {
    KeyframeCodecOptions o;
    o.depth_codec = codec;
    o.color_codec = "png";
    const EncodedKeyframe e = encodeKeyframe(kf, o);
    const Keyframe back = decodeKeyframe(e);
    EXPECT_EQ(back.robot_id, 2);
    EXPECT_EQ(back.index, 7);
    EXPECT_EQ(back.frame.sequence, 42);
    EXPECT_DOUBLE_EQ(back.frame.timestamp_s, 1.25);
    ASSERT_TRUE(back.frame.T_world_camera_gt.has_value());
    EXPECT_NEAR(back.frame.T_world_camera_gt->translation().z(), 3.0, 1e-12);
    expectSameDepth(kf.frame.depth, back.frame.depth, 5000.0);
    ASSERT_EQ(back.frame.color.width(), 80);
    EXPECT_TRUE(std::equal(kf.frame.color.data(), kf.frame.color.data() + 80 * 60 * 3,
                           back.frame.color.data()))
        << "png colour is lossless";
  }
}

TEST(KeyframeCodec, UnknownCodecAndBadDataAreInputErrors) {
  const Keyframe kf = syntheticKeyframe(32, 24);
  KeyframeCodecOptions o;
  o.depth_codec = "lzma";
  EXPECT_THROW(encodeKeyframe(kf, o), InputError);
  EncodedKeyframe e = encodeKeyframe(kf);
  e.depth_codec = "lzma";
  EXPECT_THROW(decodeKeyframe(e), InputError);
  e = encodeKeyframe(kf);
  e.depth.resize(e.depth.size() / 2);
  EXPECT_THROW(decodeKeyframe(e), InputError);
  e = encodeKeyframe(kf);
  e.color.resize(10);
  EXPECT_THROW(decodeKeyframe(e), InputError);
}

std::string inputErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected InputError";
  return "";
}

/// Writes a big-endian value into the PNG IHDR (width at 16, height at 20) or after a JPEG SOF0
/// marker (height, then width), leaving the too-short image data behind it.
void claimSize(std::vector<std::uint8_t>& b, std::uint32_t width, std::uint32_t height) {
  const auto put = [&](std::size_t at, std::uint32_t v, int bytes) {
    for (int i = 0; i < bytes; ++i)
      b[at + i] = static_cast<std::uint8_t>(v >> (8 * (bytes - 1 - i)));
  };
  if (b[1] == 'P') {
    put(16, width, 4);
    put(20, height, 4);
    return;
  }
  for (std::size_t i = 0; i + 9 < b.size(); ++i)
    if (b[i] == 0xFF && b[i + 1] == 0xC0) {
      put(i + 5, height, 2);
      put(i + 7, width, 2);
      return;
    }
  ADD_FAILURE() << "no SOF0 marker";
}

TEST(KeyframeCodec, ClaimedSizesAreBoundedBeforeAllocating) {
  // Fuzz finding keyframe_codec/huge-size-17s: a keyframe claiming a 10304x10280 depth image
  // allocated ~600 MB before its payload turned out to be too short.
  const Keyframe kf = syntheticKeyframe(32, 24);
  const EncodedKeyframe rans8 = encodeKeyframe(kf);
  EXPECT_NE(inputErrorOf([&] {
              (void)decodeDepth(rans8.depth.data(), rans8.depth.size(), "palette_rans8", 10304,
                                10280, 1000.0);
            }).find("bad size 10304x10280"),
            std::string::npos);
  // A depth PNG whose header disagrees with the keyframe's size is refused before cv::imdecode
  // allocates what the header claims.
  EncodedKeyframe e = encodeKeyframe(kf, [] {
    KeyframeCodecOptions o;
    o.depth_codec = "png";
    o.color_codec = "jpeg";
    return o;
  }());
  claimSize(e.depth, 30000, 30000);
  EXPECT_NE(inputErrorOf([&] {
              (void)decodeKeyframe(e);
            }).find("depth: 30000x30000 image, expected 32x24"),
            std::string::npos);
  // A colour JPEG claiming more than 16 Mpixel (the image/decode-bomb-128s shape) likewise.
  e = encodeKeyframe(kf);
  claimSize(e.color, 4097, 4097);
  EXPECT_NE(inputErrorOf([&] { (void)decodeKeyframe(e); }).find("colour: bad size 4097x4097"),
            std::string::npos);
}

/// FNV-1a of a byte string.
std::uint64_t fnv1a(const std::vector<std::uint8_t>& bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (const std::uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h;
}

/// Round trip of random images of each width through `codec`: depth with large jumps (escaped
/// residuals, some beyond 16 bits) and, with wide_range, more distinct values than a palette
/// holds (ranks = values). `high_edge` adds values near 65535 to the wide-range images.
void roundTripWidths(const std::string& codec, const std::vector<int>& widths, unsigned seed,
                     int tall_from, int tall, int short_height, bool high_edge) {
  std::mt19937 rng(seed);
  for (const int width : widths) {
    for (const bool wide_range : {false, true}) {
      SCOPED_TRACE(codec + " width " + std::to_string(width) + (wide_range ? " wide" : ""));
      const int height = width >= tall_from ? tall : short_height;
      DepthImage d(width, height);
      std::uniform_int_distribution<int> pick(0, 9);
      std::uniform_int_distribution<int> any(1, 65535);
      for (int v = 0; v < height; ++v)
        for (int u = 0; u < width; ++u) {
          const int k = pick(rng);
          int units = 0;
          if (wide_range)
            units = k == 0 ? 0 : (high_edge && k < 3 ? 65535 - u : any(rng));
          else
            units = k == 0 ? 0 : (k == 1 ? 40000 + 7 * u : 5000 + 5 * (u + v));
          d.at(u, v) = static_cast<float>(units / 5000.0);
        }
      const auto bytes = encodeDepth(d, codec, 5000.0);
      const DepthImage back = decodeDepth(bytes.data(), bytes.size(), codec, width, height, 5000.0);
      expectSameDepth(d, back, 5000.0);
    }
  }
}

TEST(KeyframeCodec, PaletteRans8LanesEscapesAndNoPalette) {
  // Widths of 1, 2, 4 and 8 strips (8 lanes from 64 on, a multiple of 8): every width up to 80,
  // then 640.
  std::vector<int> widths;
  for (int w = 1; w <= 80; ++w) widths.push_back(w);
  for (const int w : {88, 120, 128, 632, 640}) widths.push_back(w);
  roundTripWidths("palette_rans8", widths, 22, 600, 40, 7, true);
}

TEST(KeyframeCodec, PaletteRans8ErrorsNameTheCodec) {
  // Truncated and flipped streams of a 640-wide image (eight lanes) are InputErrors that say
  // which codec failed, never a crash or a wrong-sized image.
  const DepthImage depth = syntheticDepth(640, 24, 9, 5000.0);
  const auto bytes = encodeDepth(depth, "palette_rans8", 5000.0);
  EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + 4), "MFN8");
  EXPECT_EQ(bytes[10], 8) << "eight strips at 640";
  for (std::size_t n = 0; n < bytes.size(); n += 1 + n / 5) {
    const std::string what =
        inputErrorOf([&] { (void)decodeDepth(bytes.data(), n, "palette_rans8", 640, 24, 5000.0); });
    EXPECT_NE(what.find("palette_rans8"), std::string::npos) << n << ": " << what;
  }
  std::mt19937 rng(8);
  for (int trial = 0; trial < 300; ++trial) {
    auto bad = bytes;
    for (int k = 0; k < 1 + trial % 4; ++k)
      bad[10 + rng() % (bad.size() - 10)] ^= static_cast<std::uint8_t>(1 + rng() % 255);
    try {
      const DepthImage d = decodeDepth(bad.data(), bad.size(), "palette_rans8", 640, 24, 5000.0);
      EXPECT_EQ(d.pixelCount(), 640u * 24u);
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("palette_rans8"), std::string::npos) << e.what();
    }
  }
  // Another magic is refused (the magic is the format tag).
  auto renamed = bytes;
  renamed[3] = 'X';
  EXPECT_NE(inputErrorOf([&] {
              (void)decodeDepth(renamed.data(), renamed.size(), "palette_rans8", 640, 24, 5000.0);
            }).find("wrong magic"),
            std::string::npos);
}

TEST(KeyframeCodec, QuantisationRoundsAndDropsInvalidDepth) {
  // Metres → units is vectorised eight pixels at a time with a scalar tail: both give
  // round(z · units), 0 for NaN, infinities and z ≤ 0, and a too-far value is an InputError.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<std::pair<float, int>> cases{{0.00011f, 1},     {0.00009f, 0}, {1.2345f, 6173},
                                                 {nan, 0},          {inf, 0},      {-inf, 0},
                                                 {-2.0f, 0},        {0.0f, 0},     {13.0f, 65000},
                                                 {13.1069f, 65535}, {1e-30f, 0},   {0.5001f, 2501}};
  for (const int width : {8, 13, 64}) {
    DepthImage d(width, 3);
    for (std::size_t i = 0; i < d.pixelCount(); ++i) d.data()[i] = cases[i % cases.size()].first;
    for (const std::string codec : {"palette_rans8", "png"}) {
      const auto bytes = encodeDepth(d, codec, 5000.0);
      const DepthImage back = decodeDepth(bytes.data(), bytes.size(), codec, width, 3, 5000.0);
      for (std::size_t i = 0; i < d.pixelCount(); ++i)
        EXPECT_EQ(std::lround(back.data()[i] * 5000.0), cases[i % cases.size()].second)
            << codec << " width " << width << " pixel " << i;
    }
    d.data()[d.pixelCount() - 1] = 13.2f;  // 66000 units
    EXPECT_THROW(encodeDepth(d, "palette_rans8", 5000.0), InputError) << width;
    d.data()[d.pixelCount() - 1] = 0.0f;
    d.data()[0] = 13.2f;
    EXPECT_THROW(encodeDepth(d, "palette_rans8", 5000.0), InputError) << width;
  }
}

TEST(KeyframeCodec, PaletteRans8FormatIsPinned) {
  // The bytes of fixed images (8 lanes at 64, 4 strips at 36, no palette at 640): a change of
  // the format must come with a new codec name and magic, not silently.
  const DepthImage depth = syntheticDepth(64, 48, 11, 1000.0);
  const auto bytes = encodeDepth(depth, "palette_rans8", 1000.0);
  EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + 4), "MFN8");
  EXPECT_EQ(bytes.size(), 2003u);
  EXPECT_EQ(fnv1a(bytes), 17366904465353583502ull);
  const auto narrow = encodeDepth(syntheticDepth(36, 20, 12, 1000.0), "palette_rans8", 1000.0);
  EXPECT_EQ(narrow.size(), 889u);
  EXPECT_EQ(fnv1a(narrow), 10746076826453111492ull);
  DepthImage wide(640, 16);
  std::mt19937 rng(3);
  for (std::size_t i = 0; i < wide.pixelCount(); ++i)
    wide.data()[i] = static_cast<float>((rng() % 60000 + 1) / 1000.0);
  const auto no_palette = encodeDepth(wide, "palette_rans8", 1000.0);
  EXPECT_EQ(no_palette.size(), 22623u);
  EXPECT_EQ(fnv1a(no_palette), 15708591714138794697ull);
}

TEST(KeyframeCodec, SevenScenesDepthIsLosslessAndSmall) {
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  const DepthImage depth = readDepthImage((dir / "frame-000100.depth.png").string(),
                                          kMillimetreDepthUnitsPerMetre, {640, 480});
  for (const auto& codec : depthCodecs()) {
    const auto bytes = encodeDepth(depth, codec, 5000.0);
    const DepthImage back = decodeDepth(bytes.data(), bytes.size(), codec, 640, 480, 5000.0);
    expectSameDepth(depth, back, 5000.0);
    if (codec.rfind("palette_", 0) == 0) {
      EXPECT_LT(bytes.size(), 70000u) << codec;  // PNG: ~115 kB
    }
  }
}

TEST(KeyframeCodec, SevenScenesDefaultKeyframeIsLosslessAndUnder100kB) {
  // Whole keyframes with the default options on frames across the kitchen sequence: depth
  // exact, every keyframe (depth + JPEG colour + header) under the 100 kB target (frame 0 is the
  // largest of the sequence at JPEG q90: 116 kB).
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  double total_bytes = 0;
  int keyframes = 0;
  for (const char* name : {"frame-000000", "frame-000250", "frame-000500", "frame-000975"}) {
    Keyframe kf;
    kf.frame.depth = readDepthImage((dir / (std::string(name) + ".depth.png")).string(),
                                    kMillimetreDepthUnitsPerMetre, {640, 480});
    kf.frame.color = readColorImage((dir / (std::string(name) + ".color.jpg")).string());
    kf.frame.intrinsics = Intrinsics{585.0, 585.0, 320.0, 240.0, 640, 480};
    for (const int threads : {1, 2}) {
      KeyframeCodecOptions o;
      o.threads = threads;
      const EncodedKeyframe e = encodeKeyframe(kf, o);
      EXPECT_EQ(e.depth_codec, "palette_rans8");
      EXPECT_LT(e.bytes(), 100000u) << name;
      EXPECT_LT(e.depth.size(), 45000u) << name;
      total_bytes += static_cast<double>(e.bytes());
      ++keyframes;
      const Keyframe back = decodeKeyframe(e, threads);
      expectSameDepth(kf.frame.depth, back.frame.depth, 5000.0);
      ASSERT_EQ(back.frame.color.width(), 640);
      double squared = 0;
      for (std::size_t i = 0; i < 640 * 480 * 3; ++i) {
        const double diff = double(back.frame.color.data()[i]) - kf.frame.color.data()[i];
        squared += diff * diff;
      }
      const double psnr = 10.0 * std::log10(255.0 * 255.0 / (squared / (640.0 * 480 * 3)));
      EXPECT_GT(psnr, 40.0) << name << ": colour is RGB, not swapped, and close to the input";
    }
  }
  EXPECT_LT(total_bytes / keyframes, 100000.0);
}

TEST(KeyframeCodec, JpegColourIsWhatOpenCvWroteAndDecodes) {
  // Colour JPEG goes through libjpeg directly (no BGR copies, no cv::Mat): the same file
  // cv::imencode wrote at the same quality, and the same pixels cv::imdecode gives, so stored
  // keyframes and peers on older builds see no change. Corrupt data is an InputError.
  const Keyframe kf = syntheticKeyframe(96, 64);
  cv::Mat rgb(64, 96, CV_8UC3, const_cast<std::uint8_t*>(kf.frame.color.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  for (const int quality : {80, 95}) {
    KeyframeCodecOptions o;
    o.jpeg_quality = quality;
    const EncodedKeyframe e = encodeKeyframe(kf, o);
    std::vector<std::uint8_t> opencv;
    ASSERT_TRUE(cv::imencode(".jpg", bgr, opencv, {cv::IMWRITE_JPEG_QUALITY, quality}));
    EXPECT_EQ(e.color, opencv) << "q" << quality;
    const Keyframe back = decodeKeyframe(e);
    cv::Mat decoded = cv::imdecode(opencv, cv::IMREAD_COLOR);
    cv::cvtColor(decoded, decoded, cv::COLOR_BGR2RGB);
    ASSERT_EQ(back.frame.color.width(), 96);
    ASSERT_EQ(back.frame.color.height(), 64);
    EXPECT_TRUE(std::equal(back.frame.color.data(), back.frame.color.data() + 96 * 64 * 3,
                           decoded.ptr<std::uint8_t>(0)))
        << "q" << quality;
  }
  EncodedKeyframe e = encodeKeyframe(kf);
  const std::vector<std::uint8_t> good = e.color;
  e.color.resize(good.size() - 40);  // cut inside the entropy-coded data
  EXPECT_NE(
      inputErrorOf([&] { (void)decodeKeyframe(e); }).find("colour: corrupt or truncated JPEG"),
      std::string::npos);
}

}  // namespace
}  // namespace mapfuse::codec
