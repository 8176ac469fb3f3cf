#pragma once
// Keyframe codec (DESIGN §6): how a keyframe travels between robots and to the server — colour and
// depth as compressed images, never point clouds. The in-process transport encodes and decodes
// exactly as the network one does, so embedded and distributed runs see the same bytes.
//
//   EncodedKeyframe e = io::encodeKeyframe(kf);          // robot side
//   Keyframe kf2      = io::decodeKeyframe(e);           // peer / server side
//
// Depth is lossless at `depth_units_per_metre` (5000 per metre keeps TUM's 0.2 mm and 7-Scenes'
// millimetres exact). Colour is lossy JPEG by default (PNG when lossless colour is wanted).
// Depth codecs: png (OpenCV), rvl (Wilson 2017), zstd (row differences), rvl_zstd, and the palette
// family (ranks among the frame's distinct values, median prediction) with zstd, an adaptive
// range coder (palette_rc), rANS (palette_rans, an earlier default; still decoded) or
// four-way interleaved rANS with a row-context model (palette_rans4, the default until session
// 5; still decoded) or the same model on eight strips as SSE2 lanes (palette_rans8, the
// default). Every depth
// container starts with its own magic, so a keyframe names and tags its format.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::io {

struct EncodedKeyframe {
  int robot_id = 1;
  std::int64_t index = 0;     ///< node index in the robot's graph
  std::int64_t sequence = 0;  ///< frame index in the robot's source sequence
  double timestamp_s = 0.0;
  Intrinsics intrinsics;                               ///< of the depth image
  std::optional<Intrinsics> color_intrinsics;          ///< when colour and depth are not registered
  std::optional<Eigen::Isometry3d> T_world_camera_gt;  ///< dataset ground truth, if any
  std::string depth_codec;                             ///< codec name (depthCodecs())
  double depth_units_per_metre = 5000.0;
  int depth_width = 0, depth_height = 0;
  std::vector<std::uint8_t> depth;  ///< encoded depth
  std::string color_codec;          ///< "jpeg", "png", or "" (no colour)
  std::vector<std::uint8_t> color;  ///< encoded colour

  /// Bytes of the payload (images) plus a fixed header estimate: what the wire carries.
  std::size_t bytes() const;
};

struct KeyframeCodecOptions {
  /// One of depthCodecs(). palette_rans8 by measurement (`mapfuse bench codec`,
  /// docs/formats.md): a third of PNG's size on Kinect depth, lossless, and the fastest of the
  /// codecs that keep a keyframe under 100 kB (palette_rans4's size, ~40 % less CPU).
  std::string depth_codec = "palette_rans8";
  std::string color_codec = "jpeg";  ///< "jpeg", "png" or "none"
  /// 1..100. 80 by measurement on the 7-Scenes kitchen (docs/distributed.md): every keyframe
  /// under 100 kB (q90: 15 % of them above), and the decoded colour closest to the dataset's own.
  int jpeg_quality = 80;
  double depth_units_per_metre = 5000.0;
  /// 2: depth and colour are encoded on two threads (about the colour's time less wall time per
  /// keyframe); 1: on the calling thread only.
  int threads = 1;

  /// "" when usable, else what is wrong.
  std::string validate() const;
};

/// Names of the lossless depth codecs this build has.
std::vector<std::string> depthCodecs();

/// Encodes a keyframe. Throws InputError for bad options, or depth beyond the 16-bit range.
EncodedKeyframe encodeKeyframe(const Keyframe& keyframe, const KeyframeCodecOptions& options = {});
/// Decodes a keyframe (`threads` 2: depth and colour on two threads). Throws InputError naming
/// what is wrong for unknown codecs, corrupt or truncated data, or sizes that disagree with the
/// intrinsics.
Keyframe decodeKeyframe(const EncodedKeyframe& encoded, int threads = 1);

/// Depth codec alone (for benchmarks and fuzzing): metres → bytes → metres.
std::vector<std::uint8_t> encodeDepth(const DepthImage& depth, const std::string& codec,
                                      double units_per_metre);
DepthImage decodeDepth(const std::uint8_t* data, std::size_t size, const std::string& codec,
                       int width, int height, double units_per_metre);

}  // namespace mapfuse::io
