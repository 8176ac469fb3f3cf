#pragma once
// What one robot hands to the server (paper §III.D): its own pose graph in its own frame, the
// link-nodes it found, its keyframes (images, for the map) and where every frame sat relative to
// its keyframe (so full trajectories follow the fused keyframe poses).
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/fusion/link.hpp"

namespace mapfuse::fusion {

/// One tracked frame relative to its keyframe.
struct FramePose {
  double timestamp_s = 0.0;
  std::int64_t keyframe = 0;  ///< node index of the robot's graph
  Eigen::Isometry3d T_keyframe_camera = Eigen::Isometry3d::Identity();
  /// Dataset ground truth (camera-to-world of the dataset's own frame), if any: for ATE.
  bool has_ground_truth = false;
  Eigen::Isometry3d T_world_camera_gt = Eigen::Isometry3d::Identity();
};

struct RobotMap {
  int robot_id = 1;
  std::string name;  ///< "robot<id>"
  PoseGraph graph;   ///< nodes (robot_id, i), odometry and loop edges, the robot's own frame
  std::vector<LinkNode> links;      ///< link-nodes this robot found (it is the observer)
  std::vector<Keyframe> keyframes;  ///< keyframes[i].index == node i (may be empty: graph only)
  std::vector<FramePose> frames;    ///< every frame that got a pose, in time order
  std::int64_t frames_lost = -1;    ///< frames whose tracking was lost so far (-1: not told)
};

}  // namespace mapfuse::fusion
