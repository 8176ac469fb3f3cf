#pragma once
// Keyframe codec (DESIGN §6): how a keyframe travels between robots and to the server — colour and
// depth as compressed images, never point clouds. The in-process transport encodes and decodes
// exactly as the network one does, so embedded and distributed runs see the same bytes.
//
//   EncodedKeyframe e = codec::encodeKeyframe(kf);          // robot side
//   Keyframe kf2      = codec::decodeKeyframe(e);           // peer / server side
//
// Depth is lossless at `depth_units_per_metre` (5000 per metre keeps TUM's 0.2 mm and 7-Scenes'
// millimetres exact) through a `depth_codec` plugin; colour is lossy JPEG by default (PNG when
// lossless colour is wanted) through a `color_codec` plugin (depth_codec.hpp, color_codec.hpp).
// A keyframe names its formats; formats of earlier builds that were dropped are refused with
// "unsupported keyframe format" saying what wrote them and what to re-encode with.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/codec/color_codec.hpp"
#include "mapfuse/codec/depth_codec.hpp"
#include "mapfuse/codec/encoded_keyframe.hpp"
#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse {
class Config;
class PluginRegistry;
}  // namespace mapfuse
namespace YAML {
class Node;
}

namespace mapfuse::codec {

/// The pipeline's `codec:` section.
struct KeyframeCodecOptions {
  /// A depth_codec type. palette_rans8 by measurement (`mapfuse bench codec`,
  /// docs/formats.md): a third of PNG's size on Kinect depth, lossless, and the fastest of the
  /// codecs that kept a keyframe under 100 kB.
  std::string depth_codec = "palette_rans8";
  std::string color_codec = "jpeg";  ///< a color_codec type, or "none"
  /// 1..100. 80 by measurement on the 7-Scenes kitchen (docs/distributed.md): every keyframe
  /// under 100 kB (q90: 15 % of them above), and the decoded colour closest to the dataset's own.
  int jpeg_quality = 80;
  /// JPEG Huffman tables optimised per image: the same decoded pixels in 2-4 % fewer bytes.
  bool jpeg_optimize = false;
  /// Depth is coded in these units: the grabber's (TUM and the simulator: 5000, 7-Scenes: 1000)
  /// gives back its depth to the bit.
  double depth_units_per_metre = 5000.0;
  /// 2: depth and colour are encoded on two threads (about the colour's time less wall time per
  /// keyframe); 1: on the calling thread only.
  int threads = 1;

  /// "" when usable, else what is wrong (codec names are checked against the built-ins).
  std::string validate() const;
};

/// Named sets of options (`codec: {profile: NAME}`): "default" (KeyframeCodecOptions{}) and
/// "live", for streaming while the robots run (docs/distributed.md, "Keyframe codec").
std::vector<std::string> codecProfiles();
/// The options of a profile; throws InputError for an unknown name.
KeyframeCodecOptions profileOptions(const std::string& profile);

/// The `codec:` section of a pipeline (keys profile, then depth, color, jpeg_quality,
/// jpeg_optimize, threads, depth_units_per_metre over the profile's values; null: the defaults).
/// Throws ConfigError with the position for unknown keys, wrong types or values.
KeyframeCodecOptions parseCodecOptions(const Config& cfg, const YAML::Node& node);

/// Encoder and decoder of keyframes with the codecs of a registry (the built-ins by default).
class KeyframeCodec {
 public:
  /// Throws InputError for bad options or a codec the registry does not have.
  explicit KeyframeCodec(const KeyframeCodecOptions& options = {});
  KeyframeCodec(const PluginRegistry& registry, const KeyframeCodecOptions& options);
  ~KeyframeCodec();
  KeyframeCodec(KeyframeCodec&&) noexcept;
  KeyframeCodec& operator=(KeyframeCodec&&) noexcept;

  /// Throws InputError for depth beyond the 16-bit range.
  EncodedKeyframe encode(const Keyframe& keyframe) const;
  /// Any format of the registry, by the names the keyframe records (`threads` 2: depth and
  /// colour on two threads). Throws InputError naming what is wrong for unknown or dropped
  /// formats, corrupt or truncated data, or sizes that disagree with the intrinsics.
  Keyframe decode(const EncodedKeyframe& encoded, int threads = 1) const;

  const KeyframeCodecOptions& options() const { return options_; }

 private:
  const PluginRegistry* registry_;
  KeyframeCodecOptions options_;
  std::unique_ptr<DepthCodec> depth_;
  std::unique_ptr<ColorCodec> color_;  ///< null for "none"
};

/// The built-in codecs (codec::registerBuiltins into a registry of their own; immutable).
const PluginRegistry& builtinCodecs();

/// Types of the built-in depth and colour codecs.
std::vector<std::string> depthCodecs();
std::vector<std::string> colorCodecs();

/// KeyframeCodec(options).encode(keyframe) with the built-in codecs.
EncodedKeyframe encodeKeyframe(const Keyframe& keyframe, const KeyframeCodecOptions& options = {});
/// KeyframeCodec().decode(encoded, threads) with the built-in codecs.
Keyframe decodeKeyframe(const EncodedKeyframe& encoded, int threads = 1);

/// The depth codec of a built-in type (default parameters), for benchmarks and fuzzing. Throws
/// InputError for unknown types and "unsupported keyframe format" for dropped ones.
std::unique_ptr<DepthCodec> makeDepthCodec(const std::string& type);
/// Depth alone, by codec type: metres -> bytes -> metres.
std::vector<std::uint8_t> encodeDepth(const DepthImage& depth, const std::string& codec,
                                      double units_per_metre);
DepthImage decodeDepth(const std::uint8_t* data, std::size_t size, const std::string& codec,
                       int width, int height, double units_per_metre);

}  // namespace mapfuse::codec
