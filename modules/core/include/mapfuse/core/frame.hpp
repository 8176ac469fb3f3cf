#pragma once
// What a grabber yields (DESIGN §1.1) and what a keyframe keeps.
#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse {

struct Frame {
  int robot_id = 1;           ///< which robot captured it
  std::int64_t sequence = 0;  ///< index in the source sequence (before stride)
  double timestamp_s = 0.0;   ///< seconds, the dataset's clock
  ColorImage color;           ///< RGB, may be empty for depth-only sources
  DepthImage depth;           ///< metres, 0 = invalid
  Intrinsics intrinsics;      ///< of the depth image
  /// Colour camera intrinsics when colour and depth are not registered; otherwise unset.
  std::optional<Intrinsics> color_intrinsics;
  /// Dataset ground truth, camera-to-world, when the dataset has it for this frame.
  std::optional<Eigen::Isometry3d> T_world_camera_gt;
  std::string source;  ///< file or device the frame came from, for messages
};

/// A frame kept by the graph builder: its images and the node it belongs to.
struct Keyframe {
  int robot_id = 1;
  std::int64_t index = 0;  ///< node index in the robot's pose graph
  Frame frame;
};

}  // namespace mapfuse
