#pragma once
// A timestamped camera-to-world trajectory (TUM convention: `timestamp tx ty tz qx qy qz qw`).
#include <vector>

#include <Eigen/Geometry>

namespace mapfuse {

struct StampedPose {
  double timestamp_s = 0.0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

using Trajectory = std::vector<StampedPose>;

}  // namespace mapfuse
