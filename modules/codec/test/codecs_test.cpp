// The codec interfaces and their registry: which formats are built in, plugins through a
// registry, formats of earlier builds refused with a message that says what to do, and the
// default codec's bytes on real data pinned.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mapfuse/codec/builtins.hpp"
#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/io/image_io.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::codec {
namespace {

template <class E>
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an error";
  return "";
}

Keyframe smallKeyframe() {
  Keyframe kf;
  kf.robot_id = 3;
  kf.index = 4;
  kf.frame.intrinsics = Intrinsics{50.0, 50.0, 16.0, 12.0, 32, 24};
  kf.frame.depth = DepthImage(32, 24);
  kf.frame.color = ColorImage(32, 24);
  for (int v = 0; v < 24; ++v)
    for (int u = 0; u < 32; ++u) {
      kf.frame.depth.at(u, v) = (u + v) % 7 == 0 ? 0.0f : static_cast<float>(1.0 + 0.001 * u);
      for (int c = 0; c < 3; ++c)
        kf.frame.color.at(u, v, c) = static_cast<std::uint8_t>(u * 8 + c * 40 + v);
    }
  return kf;
}

TEST(CodecRegistry, TheDefaultAndOneAlternativeOfEach) {
  EXPECT_EQ(depthCodecs(), (std::vector<std::string>{"palette_rans8", "png"}));
  EXPECT_EQ(colorCodecs(), (std::vector<std::string>{"jpeg", "png"}));
  PluginRegistry registry;
  registerBuiltins(registry);
  std::vector<std::string> described;
  for (const auto& d : registry.describeAll()) described.push_back(d.interface_name + "/" + d.type);
  EXPECT_EQ(described, (std::vector<std::string>{"color_codec/jpeg", "color_codec/png",
                                                 "depth_codec/palette_rans8", "depth_codec/png"}));
  // The colour quality is the jpeg codec's parameter, with its default.
  const auto descriptions = registry.describeAll();
  ASSERT_EQ(descriptions.front().params.size(), 2u);
  EXPECT_EQ(descriptions.front().params[0].name, "quality");
  EXPECT_EQ(descriptions.front().params[0].default_value, "80");
  EXPECT_EQ(descriptions.front().params[1].name, "optimize");
  EXPECT_EQ(descriptions.front().params[1].default_value, "false");
}

TEST(DroppedFormats, AreRefusedNamingWhatWroteThemAndWhatToUse) {
  const Keyframe kf = smallKeyframe();
  const std::vector<std::pair<std::string, std::string>> dropped{
      {"palette_rans4", "MFN4"}, {"palette_rans", "MFN1"}, {"palette_rc", "MFA1"},
      {"palette_zstd", "MFP1"},  {"rvl", "MFR1"},          {"rvl_zstd", "MFX1"},
      {"zstd", "MFZ1"}};
  for (const auto& [name, magic] : dropped) {
    SCOPED_TRACE(name);
    // A stored keyframe that names the format (an upload of an earlier build).
    EncodedKeyframe e = encodeKeyframe(kf);
    e.depth_codec = name;
    const std::string what = errorOf<InputError>([&] { (void)decodeKeyframe(e); });
    EXPECT_NE(what.find("unsupported keyframe format '" + name + "' (" + magic +
                        ", written by mapfuse 0.1 before the codec module"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("re-encode with depth codec 'palette_rans8'"), std::string::npos) << what;
    // The same bytes under the default's name: the magic says which format they are.
    std::vector<std::uint8_t> bytes = e.depth;
    std::memcpy(bytes.data(), magic.data(), 4);
    EXPECT_NE(errorOf<InputError>([&] {
                (void)decodeDepth(bytes.data(), bytes.size(), "palette_rans8", 32, 24, 5000.0);
              }).find("unsupported keyframe format '" + name + "'"),
              std::string::npos);
    // Asking to write it: the options say it is no longer supported.
    KeyframeCodecOptions o;
    o.depth_codec = name;
    EXPECT_NE(o.validate().find("no longer supported"), std::string::npos) << o.validate();
    EXPECT_THROW(encodeKeyframe(kf, o), InputError);
    const Config cfg = Config::fromString("codec: {depth: " + name + "}\n", "p.yaml");
    EXPECT_NE(errorOf<ConfigError>([&] {
                (void)parseCodecOptions(cfg, cfg.root()["codec"]);
              }).find("p.yaml:1:"),
              std::string::npos);
  }
}

/// A plugin's depth format: raw little-endian units.
class Raw16 final : public DepthCodec {
 public:
  struct Params {
    template <class V>
    void visit(V&) {}
    std::string validate() const { return ""; }
  };
  explicit Raw16(Params) {}
  const char* name() const override { return "raw16"; }

 protected:
  std::vector<std::uint8_t> doEncode(const std::uint16_t* units, int width,
                                     int height) const override {
    std::vector<std::uint8_t> out(2 * static_cast<std::size_t>(width) * height);
    for (std::size_t i = 0; i < out.size() / 2; ++i) {
      out[2 * i] = static_cast<std::uint8_t>(units[i]);
      out[2 * i + 1] = static_cast<std::uint8_t>(units[i] >> 8);
    }
    return out;
  }
  DepthImage doDecode(const std::uint8_t* data, std::size_t size, int width, int height,
                      double units_per_metre) const override {
    DepthImage d(width, height);
    if (size != 2 * d.pixelCount()) throw InputError("raw16: wrong size");
    for (std::size_t i = 0; i < d.pixelCount(); ++i)
      d.data()[i] = static_cast<float>(data[2 * i] | data[2 * i + 1] << 8) *
                    static_cast<float>(1.0 / units_per_metre);
    return d;
  }
};

TEST(KeyframeCodec, PluginCodecsComeFromTheRegistry) {
  PluginRegistry registry;
  registerBuiltins(registry);
  registry.of<DepthCodec>().add<Raw16>("raw16", "raw units (test plugin)");
  KeyframeCodecOptions o;
  o.depth_codec = "raw16";
  const KeyframeCodec with_plugin(registry, o);
  const Keyframe kf = smallKeyframe();
  const EncodedKeyframe e = with_plugin.encode(kf);
  EXPECT_EQ(e.depth_codec, "raw16");
  EXPECT_EQ(e.depth.size(), 2u * 32 * 24);
  const Keyframe back = with_plugin.decode(e);
  for (std::size_t i = 0; i < back.frame.depth.pixelCount(); ++i)
    ASSERT_NEAR(back.frame.depth.data()[i], kf.frame.depth.data()[i], 1e-4);
  // The same codec decodes the built-in default's keyframes too.
  const Keyframe back2 = with_plugin.decode(encodeKeyframe(kf));
  EXPECT_EQ(back2.frame.depth.pixelCount(), kf.frame.depth.pixelCount());
  // The built-ins alone do not know the plugin.
  EXPECT_NE(errorOf<InputError>([&] {
              (void)decodeKeyframe(e);
            }).find("unknown depth codec 'raw16' (palette_rans8, png)"),
            std::string::npos);
}

TEST(CodecProfiles, SelectedInYamlWithOverrides) {
  EXPECT_EQ(codecProfiles(), (std::vector<std::string>{"default", "live"}));
  const KeyframeCodecOptions defaults = profileOptions("default");
  EXPECT_EQ(defaults.jpeg_quality, KeyframeCodecOptions{}.jpeg_quality);
  EXPECT_FALSE(defaults.jpeg_optimize);
  const KeyframeCodecOptions live = profileOptions("live");
  EXPECT_EQ(live.depth_codec, "palette_rans8") << "depth stays exact";
  EXPECT_EQ(live.jpeg_quality, 60);
  EXPECT_TRUE(live.jpeg_optimize);
  EXPECT_EQ(live.validate(), "");
  const Config cfg = Config::fromString(
      "a: {profile: live}\nb: {profile: live, jpeg_quality: 90, threads: 2}\nc: {profile: lve}\n"
      "d: {jpeg_optimize: true}\n",
      "p.yaml");
  const KeyframeCodecOptions a = parseCodecOptions(cfg, cfg.root()["a"]);
  EXPECT_EQ(a.jpeg_quality, 60);
  EXPECT_TRUE(a.jpeg_optimize);
  const KeyframeCodecOptions b = parseCodecOptions(cfg, cfg.root()["b"]);
  EXPECT_EQ(b.jpeg_quality, 90) << "keys after the profile override it";
  EXPECT_TRUE(b.jpeg_optimize);
  EXPECT_EQ(b.threads, 2);
  EXPECT_NE(errorOf<ConfigError>([&] {
              (void)parseCodecOptions(cfg, cfg.root()["c"]);
            }).find("p.yaml:3:"),
            std::string::npos);
  EXPECT_TRUE(parseCodecOptions(cfg, cfg.root()["d"]).jpeg_optimize);
  EXPECT_THROW(profileOptions("lve"), InputError);
}

TEST(JpegColour, OptimizedHuffmanTablesKeepThePixelsInFewerBytes) {
  // A textured image: optimize changes only the entropy coding, so the decoded colour is the
  // same, and the stream is smaller than with the standard tables.
  Keyframe kf = smallKeyframe();
  kf.frame.color = ColorImage(160, 120);
  kf.frame.intrinsics = Intrinsics{100.0, 100.0, 80.0, 60.0, 160, 120};
  kf.frame.depth = DepthImage();
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 160; ++u)
      for (int c = 0; c < 3; ++c)
        kf.frame.color.at(u, v, c) =
            static_cast<std::uint8_t>((u * u / 7 + v * (c + 3) + ((u ^ v) & 15) * 5) & 0xff);
  KeyframeCodecOptions o;
  o.jpeg_quality = 70;
  const EncodedKeyframe standard = encodeKeyframe(kf, o);
  o.jpeg_optimize = true;
  const EncodedKeyframe optimized = encodeKeyframe(kf, o);
  EXPECT_LT(optimized.color.size(), standard.color.size());
  const Keyframe a = decodeKeyframe(standard), b = decodeKeyframe(optimized);
  ASSERT_EQ(a.frame.color.pixelCount(), b.frame.color.pixelCount());
  EXPECT_TRUE(
      std::equal(a.frame.color.data(), a.frame.color.data() + 3 * 160 * 120, b.frame.color.data()));
}

/// FNV-1a of a byte string.
std::uint64_t fnv1a(const std::vector<std::uint8_t>& bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (const std::uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h;
}

TEST(KeyframeCodec, DefaultBytesOnTheKitchenArePinned) {
  // Golden check: the default codecs (palette_rans8 + JPEG q80) write exactly the bytes they
  // wrote before the codec module (values from that build), so stored uploads, peers on the
  // other build and every result computed from decoded keyframes stay the same.
  MAPFUSE_REQUIRE_DATA(dir, "7scenes-redkitchen");
  struct Golden {
    const char* frame;
    std::size_t depth_bytes, color_bytes;
    std::uint64_t depth_hash, color_hash;
  };
  const Golden golden[] = {
      {"frame-000000", 43984u, 52795u, 1757118812909259187ull, 8785122844024541907ull},
      {"frame-000500", 40270u, 45365u, 4175344796268168125ull, 3125345369644729298ull},
  };
  for (const Golden& g : golden) {
    Keyframe kf;
    kf.frame.depth = io::readDepthImage((dir / (std::string(g.frame) + ".depth.png")).string(),
                                        io::kMillimetreDepthUnitsPerMetre, {640, 480});
    kf.frame.color = io::readColorImage((dir / (std::string(g.frame) + ".color.jpg")).string());
    kf.frame.intrinsics = Intrinsics{585.0, 585.0, 320.0, 240.0, 640, 480};
    const EncodedKeyframe e = encodeKeyframe(kf);
    EXPECT_EQ(e.depth.size(), g.depth_bytes) << g.frame;
    EXPECT_EQ(e.color.size(), g.color_bytes) << g.frame;
    EXPECT_EQ(fnv1a(e.depth), g.depth_hash) << g.frame;
    EXPECT_EQ(fnv1a(e.color), g.color_hash) << g.frame;
  }
}

}  // namespace
}  // namespace mapfuse::codec
