#pragma once
// Where every robot and camera is at time t: the planar path pose lifted to 3D, and the camera
// mount (optical axis along the robot's heading, image x to its right, image y down, tilted down
// by tilt_deg).
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/sim/path.hpp"
#include "mapfuse/sim/scene.hpp"

namespace mapfuse::sim {

/// Base frame on the floor: x forward, z up.
Eigen::Isometry3d baseToWorld(const PlanarPose& pose);
/// T_base_camera of the mount.
Eigen::Isometry3d cameraToBase(const CameraParams& camera);

class SceneMotion {
 public:
  explicit SceneMotion(const Scene& scene);
  /// Timestamp of frame f, seconds (f / rate_hz).
  double frameTime(int frame) const { return frame / rate_hz_; }
  /// T_world_base of every robot at time t.
  std::vector<Eigen::Isometry3d> basesAt(double t_s) const;
  /// T_world_camera of robot i at time t.
  Eigen::Isometry3d cameraAt(std::size_t robot, double t_s) const;
  const std::vector<Path>& paths() const { return paths_; }

 private:
  std::vector<Path> paths_;
  Eigen::Isometry3d T_base_camera_;
  double rate_hz_;
};

}  // namespace mapfuse::sim
