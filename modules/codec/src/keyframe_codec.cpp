// Keyframes <-> EncodedKeyframe through the registry's depth and colour codecs.
#include "mapfuse/codec/keyframe_codec.hpp"

#include <cmath>
#include <exception>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>

#include "legacy_formats.hpp"
#include "mapfuse/codec/builtins.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse::codec {
namespace {

constexpr std::size_t kHeaderBytes = 160;  // ids, stamps, intrinsics, pose, codec names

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

bool contains(const std::vector<std::string>& names, const std::string& name) {
  for (const auto& n : names)
    if (n == name) return true;
  return false;
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

/// A codec of `registry` by type: dropped formats and unknown types are InputErrors that say so.
/// `params` (a map or null) are the type's parameters.
template <class Interface>
std::unique_ptr<Interface> create(const PluginRegistry& registry, const std::string& type,
                                  const char* what, const YAML::Node& params = YAML::Node()) {
  if constexpr (std::is_same_v<Interface, DepthCodec>)
    if (droppedDepthFormat(type)) throwDroppedFormat(type);
  const Registry<Interface>& codecs = registry.of<Interface>();
  if (!codecs.has(type))
    throw InputError(std::string("unknown ") + what + " codec '" + type + "' (" +
                     joined(codecs.types()) + ")");
  const Config none = Config::fromString("{}", "<codec options>");
  return codecs.create(none, StageSpec{type, params, YAML::Node()});
}

std::unique_ptr<ColorCodec> createColor(const PluginRegistry& registry,
                                        const KeyframeCodecOptions& o) {
  if (o.color_codec == "none") return nullptr;
  YAML::Node params;
  if (o.color_codec == "jpeg") {
    params["quality"] = o.jpeg_quality;
    params["optimize"] = o.jpeg_optimize;
  }
  return create<ColorCodec>(registry, o.color_codec, "colour", params);
}

const KeyframeCodec& defaultCodec() {
  static const KeyframeCodec codec;  // immutable: the codecs keep no state between calls
  return codec;
}

}  // namespace

std::size_t EncodedKeyframe::bytes() const {
  return kHeaderBytes + depth.size() + color.size();
}

std::string KeyframeCodecOptions::validate() const {
  if (droppedDepthFormat(depth_codec))
    return "depth codec '" + depth_codec + "' is no longer supported (" + joined(depthCodecs()) +
           ")";
  if (!contains(depthCodecs(), depth_codec))
    return "unknown depth codec '" + depth_codec + "' (" + joined(depthCodecs()) + ")";
  if (color_codec != "none" && !contains(colorCodecs(), color_codec))
    return "unknown colour codec '" + color_codec + "' (" + joined(colorCodecs()) + ", none)";
  if (jpeg_quality < 1 || jpeg_quality > 100) return "jpeg_quality must be in 1..100";
  if (threads < 1 || threads > 2) return "threads must be 1 or 2";
  if (!(depth_units_per_metre > 0.0) || !std::isfinite(depth_units_per_metre))
    return "depth_units_per_metre must be positive";
  return "";
}

std::vector<std::string> codecProfiles() {
  return {"default", "live"};
}

KeyframeCodecOptions profileOptions(const std::string& profile) {
  KeyframeCodecOptions o;
  if (profile == "default") return o;
  if (profile == "live") {
    // ≤ 100 kB per keyframe on the 7-Scenes kitchen and the simulator, joint ATE within 0.2 mm
    // of the default's (docs/distributed.md, "Keyframe codec"): the depth stays exact, the
    // colour is coded coarser, with its Huffman tables optimised.
    o.jpeg_quality = 60;
    o.jpeg_optimize = true;
    return o;
  }
  std::string names;
  for (const auto& p : codecProfiles()) names += (names.empty() ? "" : ", ") + p;
  throw InputError("unknown codec profile '" + profile + "' (" + names + ")");
}

KeyframeCodecOptions parseCodecOptions(const Config& cfg, const YAML::Node& node) {
  KeyframeCodecOptions o;
  if (!node || node.IsNull()) return o;
  checkKeys(cfg, node,
            {"profile", "depth", "color", "jpeg_quality", "jpeg_optimize", "threads",
             "depth_units_per_metre"},
            "codec");
  try {
    if (node["profile"]) {
      const std::string profile = node["profile"].as<std::string>();
      if (!contains(codecProfiles(), profile))
        throw ConfigError(cfg.where(node["profile"]) + ": codec: unknown profile '" + profile +
                          "' (" + joined(codecProfiles()) + ")");
      o = profileOptions(profile);
    }
    if (node["depth"]) o.depth_codec = node["depth"].as<std::string>();
    if (node["color"]) o.color_codec = node["color"].as<std::string>();
    if (node["jpeg_quality"]) o.jpeg_quality = node["jpeg_quality"].as<int>();
    if (node["jpeg_optimize"]) o.jpeg_optimize = node["jpeg_optimize"].as<bool>();
    if (node["threads"]) o.threads = node["threads"].as<int>();
    if (node["depth_units_per_metre"])
      o.depth_units_per_metre = node["depth_units_per_metre"].as<double>();
  } catch (const YAML::BadConversion& e) {
    throw ConfigError(cfg.file() + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": wrong type in codec: " + e.msg);
  }
  if (const std::string why = o.validate(); !why.empty())
    throw ConfigError(cfg.where(node) + ": codec: " + why);
  return o;
}

const PluginRegistry& builtinCodecs() {
  // Filled once, then only read: of() finds both interfaces' registries without inserting.
  static PluginRegistry registry;
  static const bool filled = (registerBuiltins(registry), true);
  (void)filled;
  return registry;
}

std::vector<std::string> depthCodecs() {
  return builtinCodecs().of<DepthCodec>().types();
}

std::vector<std::string> colorCodecs() {
  return builtinCodecs().of<ColorCodec>().types();
}

KeyframeCodec::KeyframeCodec(const KeyframeCodecOptions& options)
    : KeyframeCodec(builtinCodecs(), options) {}

KeyframeCodec::KeyframeCodec(const PluginRegistry& registry, const KeyframeCodecOptions& options)
    : registry_(&registry), options_(options) {
  if (options.jpeg_quality < 1 || options.jpeg_quality > 100 || options.threads < 1 ||
      options.threads > 2 || !(options.depth_units_per_metre > 0.0) ||
      !std::isfinite(options.depth_units_per_metre))
    throw InputError("keyframe codec: " + options.validate());
  depth_ = create<DepthCodec>(registry, options.depth_codec, "depth");
  color_ = createColor(registry, options);
}

KeyframeCodec::~KeyframeCodec() = default;
KeyframeCodec::KeyframeCodec(KeyframeCodec&&) noexcept = default;
KeyframeCodec& KeyframeCodec::operator=(KeyframeCodec&&) noexcept = default;

EncodedKeyframe KeyframeCodec::encode(const Keyframe& keyframe) const {
  const Frame& f = keyframe.frame;
  EncodedKeyframe e;
  e.robot_id = keyframe.robot_id;
  e.index = keyframe.index;
  e.sequence = f.sequence;
  e.timestamp_s = f.timestamp_s;
  e.intrinsics = f.intrinsics;
  e.color_intrinsics = f.color_intrinsics;
  e.T_world_camera_gt = f.T_world_camera_gt;
  e.depth_codec = options_.depth_codec;
  e.depth_units_per_metre = options_.depth_units_per_metre;
  e.depth_width = f.depth.width();
  e.depth_height = f.depth.height();
  const bool has_depth = !f.depth.empty();
  const bool has_color = !f.color.empty() && color_;
  auto color = [&] {
    if (!has_color) return;
    e.color_codec = options_.color_codec;
    e.color = color_->encode(f.color);
  };
  auto depth = [&] {
    if (has_depth) e.depth = depth_->encode(f.depth, options_.depth_units_per_metre);
  };
  runBoth(options_.threads >= 2 && has_depth && has_color, color, depth);
  return e;
}

Keyframe KeyframeCodec::decode(const EncodedKeyframe& e, int threads) const {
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
  // The keyframe's own formats: ours when they are the same, else the registry's.
  std::unique_ptr<DepthCodec> other_depth;
  const DepthCodec* depth_codec = depth_.get();
  if (!e.depth.empty() && e.depth_codec != options_.depth_codec) {
    other_depth = create<DepthCodec>(*registry_, e.depth_codec, "depth");
    depth_codec = other_depth.get();
  }
  std::unique_ptr<ColorCodec> other_color;
  const ColorCodec* color_codec = color_.get();
  if (!e.color.empty() && (!color_ || e.color_codec != options_.color_codec)) {
    if (e.color_codec == "none" || !registry_->of<ColorCodec>().has(e.color_codec))
      throw InputError(f.source + ": unknown colour codec '" + e.color_codec + "'");
    other_color = create<ColorCodec>(*registry_, e.color_codec, "colour");
    color_codec = other_color.get();
  }
  auto color = [&] {
    if (!e.color.empty()) f.color = color_codec->decode(e.color.data(), e.color.size());
  };
  auto depth = [&] {
    if (!e.depth.empty())
      f.depth = depth_codec->decode(e.depth.data(), e.depth.size(), e.depth_width, e.depth_height,
                                    e.depth_units_per_metre);
  };
  runBoth(threads >= 2 && !e.depth.empty() && !e.color.empty(), color, depth);
  return kf;
}

EncodedKeyframe encodeKeyframe(const Keyframe& keyframe, const KeyframeCodecOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw InputError("keyframe codec: " + why);
  return KeyframeCodec(options).encode(keyframe);
}

Keyframe decodeKeyframe(const EncodedKeyframe& encoded, int threads) {
  return defaultCodec().decode(encoded, threads);
}

std::unique_ptr<DepthCodec> makeDepthCodec(const std::string& type) {
  return create<DepthCodec>(builtinCodecs(), type, "depth");
}

std::vector<std::uint8_t> encodeDepth(const DepthImage& depth, const std::string& codec,
                                      double units_per_metre) {
  return makeDepthCodec(codec)->encode(depth, units_per_metre);
}

DepthImage decodeDepth(const std::uint8_t* data, std::size_t size, const std::string& codec,
                       int width, int height, double units_per_metre) {
  return makeDepthCodec(codec)->decode(data, size, width, height, units_per_metre);
}

}  // namespace mapfuse::codec
