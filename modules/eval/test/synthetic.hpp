#pragma once
// Small analytic trajectories for the eval tests: a camera moving along a smooth 3D curve while
// turning, sampled at 30 Hz.
#include <cmath>
#include <random>

#include "mapfuse/core/se3.hpp"
#include "mapfuse/core/trajectory.hpp"

namespace mapfuse::eval::test {

inline Trajectory smoothTrajectory(std::size_t n, double t0_s = 0.0, double rate_hz = 30.0) {
  Trajectory traj;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    StampedPose p;
    p.timestamp_s = t0_s + t;
    p.T_world_camera.linear() = expSO3(Eigen::Vector3d(0.1 * std::sin(t), 0.05 * t, 0.3 * t));
    p.T_world_camera.translation() =
        Eigen::Vector3d(1.5 * std::cos(0.4 * t), 1.0 * std::sin(0.4 * t), 0.2 * std::sin(t));
    traj.push_back(p);
  }
  return traj;
}

/// Every pose left-multiplied by T (a different world frame), optionally scaled about the origin.
inline Trajectory transformed(const Trajectory& in, const Eigen::Isometry3d& T,
                              double scale = 1.0) {
  Trajectory out = in;
  for (auto& p : out) {
    Eigen::Isometry3d q = T * p.T_world_camera;
    q.translation() = scale * (T.linear() * p.T_world_camera.translation()) + T.translation();
    p.T_world_camera = q;
  }
  return out;
}

inline Eigen::Isometry3d someRigidTransform() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = expSO3(Eigen::Vector3d(0.3, -0.7, 1.2));
  T.translation() = Eigen::Vector3d(2.0, -1.0, 0.5);
  return T;
}

}  // namespace mapfuse::eval::test
