#pragma once
// Pinhole intrinsics of an RGB-D camera (pixels). Both images of a frame share them unless a
// grabber says otherwise; 7-Scenes colour and depth are not registered (see io/seven_scenes.hpp).
#include <string>

#include <Eigen/Core>

namespace mapfuse {

struct Intrinsics {
  double fx = 525.0;  ///< focal length along u, pixels
  double fy = 525.0;  ///< focal length along v, pixels
  double cx = 319.5;  ///< principal point u, pixels
  double cy = 239.5;  ///< principal point v, pixels
  int width = 640;    ///< image width, pixels
  int height = 480;   ///< image height, pixels

  /// "" when usable, otherwise what is wrong ("fx is 0", "cx is NaN", ...).
  std::string validate() const;

  /// Back-projects pixel (u, v) with depth z (metres) into the camera frame.
  Eigen::Vector3d backProject(double u, double v, double z) const {
    return {(u - cx) * z / fx, (v - cy) * z / fy, z};
  }
  /// Projects a camera-frame point to pixel coordinates (no bounds check).
  Eigen::Vector2d project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
  /// Kinect v1 defaults as used by TUM RGB-D and the simulator.
  static Intrinsics kinectV1() { return {}; }
};

}  // namespace mapfuse
