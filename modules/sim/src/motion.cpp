#include "mapfuse/sim/motion.hpp"

#include <cmath>

#include "mapfuse/core/camera_mount.hpp"

namespace mapfuse::sim {

Eigen::Isometry3d baseToWorld(const PlanarPose& pose) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(pose.yaw_rad, Eigen::Vector3d::UnitZ()).matrix();
  T.translation() = Eigen::Vector3d(pose.xy.x(), pose.xy.y(), 0.0);
  return T;
}

Eigen::Isometry3d cameraToBase(const CameraParams& c) {
  return forwardCameraOnBase(Eigen::Vector3d(c.mount_forward_m, 0.0, c.mount_height_m), c.tilt_deg);
}

SceneMotion::SceneMotion(const Scene& scene)
    : T_base_camera_(cameraToBase(scene.camera)), rate_hz_(scene.camera.rate_hz) {
  for (const auto& r : scene.robots)
    paths_.emplace_back(r.waypoints, r.params.speed_mps, r.params.turn_radius_m,
                        r.params.start_delay_s);
}

std::vector<Eigen::Isometry3d> SceneMotion::basesAt(double t_s) const {
  std::vector<Eigen::Isometry3d> out;
  out.reserve(paths_.size());
  for (const auto& p : paths_) out.push_back(baseToWorld(p.at(t_s)));
  return out;
}

Eigen::Isometry3d SceneMotion::cameraAt(std::size_t robot, double t_s) const {
  return baseToWorld(paths_.at(robot).at(t_s)) * T_base_camera_;
}

}  // namespace mapfuse::sim
