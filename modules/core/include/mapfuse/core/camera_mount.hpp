#pragma once
// Where a ground robot's camera sits on its base: the one mount convention the simulator renders
// with and the server uses to place other robots' bodies (fusion/body_carve.hpp).
#include <Eigen/Geometry>

namespace mapfuse {

/// T_base_camera of a camera on a ground robot: the base frame has x forward, y left, z up; the
/// optical axis looks along x tilted down by tilt_deg, image x to the robot's right, image y
/// down; the optical centre at `position_m` in the base frame.
Eigen::Isometry3d forwardCameraOnBase(const Eigen::Vector3d& position_m, double tilt_deg);

}  // namespace mapfuse
