#include "mapfuse/core/camera_mount.hpp"

#include <cmath>

namespace mapfuse {

Eigen::Isometry3d forwardCameraOnBase(const Eigen::Vector3d& position_m, double tilt_deg) {
  const double tilt = tilt_deg * M_PI / 180.0;
  Eigen::Matrix3d R;
  R.col(2) = Eigen::Vector3d(std::cos(tilt), 0.0, -std::sin(tilt));  // optical axis
  R.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);                        // image x: robot's right
  R.col(1) = R.col(2).cross(R.col(0));                               // image y: down
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = position_m;
  return T;
}

}  // namespace mapfuse
