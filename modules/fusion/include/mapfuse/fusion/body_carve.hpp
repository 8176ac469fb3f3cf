#pragma once
// Robots out of each other's maps (server side). A robot that another robot's camera saw is in
// that robot's keyframes; mapped at the fused poses it leaves blobs and trails in the map, since
// it moved. On the server the fused trajectories say where every robot of a group was at any
// time, so each keyframe can lose the depth readings that fall inside another robot's body:
//
//   for keyframe k of robot A (time t, fused pose T_world_A):
//     for every other robot B of A's group with a known body:
//       T_world_B(t)   B's fused camera trajectory interpolated at t (io::poseAtTime)
//       T_A_base       = T_world_A⁻¹ · T_world_B(t) · T_base_camera⁻¹   B's body in A's camera
//     carveBoxes(depth of k, T_A_base · body box grown by the margin)
//
// The robots' own detector masks (links.mask_detections) act earlier, on every frame, but only
// where the detector fired; this carve covers every keyframe and needs no detection.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/fusion/fuser.hpp"
#include "mapfuse/fusion/keyframe_images.hpp"
#include "mapfuse/fusion/robot_map.hpp"

namespace mapfuse::fusion {

/// A robot's body: a box in its base frame (x forward, y left, z up, origin on the floor under
/// the base centre) and where its camera sits on the base.
struct RobotBody {
  Eigen::Vector3d min_m{-0.18, -0.18, 0.02};
  Eigen::Vector3d max_m{0.18, 0.18, 0.47};
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
};

/// A body box placed in a camera's frame: T_camera_base and the box in base coordinates.
struct PlacedBody {
  Eigen::Isometry3d T_camera_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero(), max_m = Eigen::Vector3d::Zero();
};

/// Sets to 0 every depth pixel whose back-projected point lies inside one of the boxes, each
/// grown by `margin_m` sideways and on top but not below its bottom (the floor under a robot
/// stays). Only the pixels inside the projection of a box's corners are tested (the whole image
/// when a corner is behind the camera). `K` must match the image's size (InputError otherwise).
/// Returns how many pixels were cleared; with `cleared`, their row-major indices are appended.
std::size_t carveBoxes(DepthImage& depth, const Intrinsics& K, const std::vector<PlacedBody>& boxes,
                       double margin_m, std::vector<std::uint32_t>* cleared = nullptr);

/// The pipeline's `fusion.carve` section.
struct BodyCarveParams {
  bool enabled = true;     ///< carve when bodies are known (a simulated scene, or `body_*` given)
  double margin_m = 0.06;  ///< boxes grow by this sideways and on top
  /// A robot's pose at a keyframe's time is interpolated between fused poses at most this far
  /// apart, or taken from the nearest one at most this far away (before it started, after it
  /// ended).
  double max_gap_s = 1.0;
  /// The body when the pipeline has no simulated scene to take it from (all empty: none):
  std::vector<double> body_min_m;  ///< box corner in the base frame [x, y, z] (z up, floor 0)
  std::vector<double> body_max_m;  ///< opposite corner
  std::vector<double> camera_m;    ///< optical centre in the base frame [forward, left, up]
  double camera_tilt_deg = 0.0;    ///< downward tilt of the optical axis

  template <class V>
  void visit(V& v) {
    v.param("enabled", enabled, "",
            "Clear other robots' bodies from every keyframe before mapping (needs the bodies: "
            "a simulated scene's robots, or body_min_m / body_max_m / camera_m).");
    v.param("margin_m", margin_m, "m", "Grow each body box by this sideways and on top.");
    v.param("max_gap_s", max_gap_s, "s",
            "Interpolate a robot's fused trajectory across gaps up to this long, and hold its "
            "first and last pose this long.");
    v.param("body_min_m", body_min_m, "m",
            "Body box corner [x, y, z] in the base frame (x forward, z up, floor at 0).");
    v.param("body_max_m", body_max_m, "m", "Opposite corner of the body box.");
    v.param("camera_m", camera_m, "m", "Camera optical centre in the base frame [x, y, z].");
    v.param("camera_tilt_deg", camera_tilt_deg, "deg", "Downward tilt of the camera.");
  }
  std::string validate() const;
  /// The body these parameters describe; requires body_min_m, body_max_m and camera_m.
  RobotBody body() const;
  bool hasBody() const { return !body_min_m.empty(); }
};

struct BodyCarveStats {
  std::size_t keyframes = 0;         ///< keyframes looked at (fused, with depth)
  std::size_t keyframes_carved = 0;  ///< keyframes that lost pixels
  std::size_t pixels = 0;            ///< depth pixels cleared
  std::size_t placements = 0;        ///< (keyframe, other robot) pairs with a pose
};

/// Clears, in every keyframe of `maps` with a node in fusion.graph, the bodies of the other
/// robots of its group (`bodies` by robot id; robots without one are not carved) at their fused
/// `trajectories` (every frame, in the group's frame) at the keyframe's time.
BodyCarveStats carveRobotBodies(std::vector<RobotMap>& maps, const FusionResult& fusion,
                                const std::map<int, Trajectory>& trajectories,
                                const std::map<int, RobotBody>& bodies,
                                const BodyCarveParams& params);

/// Per keyframe, the depth pixels a carve cleared (row-major indices, ascending).
using CarveMasks = std::map<NodeId, std::vector<std::uint32_t>>;

/// The same carve over keyframes read one at a time (the server's, kept encoded): the images are
/// not changed; `masks` gets each carved keyframe's cleared pixels (KeyframeStore::addMask), the
/// pixels the carve above clears in place. `robots`: whose keyframes, in this order.
BodyCarveStats carveRobotBodies(const KeyframeImages& images, const std::vector<int>& robots,
                                const FusionResult& fusion,
                                const std::map<int, Trajectory>& trajectories,
                                const std::map<int, RobotBody>& bodies,
                                const BodyCarveParams& params, CarveMasks& masks);

}  // namespace mapfuse::fusion
