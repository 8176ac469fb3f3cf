#pragma once
// A keyframe as it travels between robots and to the server (keyframe_codec.hpp encodes and
// decodes it): ids, stamps, intrinsics and pose as fields, depth and colour as compressed images
// named by their codec types. Transports and stores need only this type.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::codec {

struct EncodedKeyframe {
  int robot_id = 1;
  std::int64_t index = 0;     ///< node index in the robot's graph
  std::int64_t sequence = 0;  ///< frame index in the robot's source sequence
  double timestamp_s = 0.0;
  Intrinsics intrinsics;                               ///< of the depth image
  std::optional<Intrinsics> color_intrinsics;          ///< when colour and depth are not registered
  std::optional<Eigen::Isometry3d> T_world_camera_gt;  ///< dataset ground truth, if any
  std::string depth_codec;                             ///< depth_codec type (depthCodecs())
  double depth_units_per_metre = 5000.0;
  int depth_width = 0, depth_height = 0;
  std::vector<std::uint8_t> depth;  ///< encoded depth
  std::string color_codec;          ///< color_codec type (colorCodecs()), or "" (no colour)
  std::vector<std::uint8_t> color;  ///< encoded colour

  /// Bytes of the payload (images) plus a fixed header estimate: what the wire carries.
  std::size_t bytes() const;
};

}  // namespace mapfuse::codec
