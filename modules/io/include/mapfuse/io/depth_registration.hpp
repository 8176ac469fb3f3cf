#pragma once
// Depth-to-colour registration for RGB-D sensors whose depth image is not registered to the
// colour image (two cameras side by side: Kinect v1/v2 without the driver's registration,
// RealSense without align_depth, Azure Kinect's raw depth): every depth pixel is back-projected
// with the depth camera's K, moved by the extrinsic T_color_depth, and projected into the colour
// camera's pixel grid, so the output is the depth the colour camera would have measured.
//
// Splatting: a depth pixel covers the colour pixels whose centres fall inside the projection of
// its square (its corners projected at its depth, as librealsense's align does), so a surface
// seen at a finer or coarser resolution leaves no holes and no pixel twice. Where several depth
// pixels land on one colour pixel the nearest wins (z-buffer): a foreground edge hides what is
// behind it instead of being overwritten by it. Colour pixels that the depth camera could not see
// (disocclusions behind foreground edges, outside its field of view) are 0 = no measurement.
// Both images must be undistorted pinhole images (camera_model.hpp does that first).
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"

namespace mapfuse::io {

/// The grabbers' `registration:` section.
struct DepthRegistrationParams {
  bool enabled = false;
  /// T_color_depth as tx ty tz qx qy qz qw (TUM order): maps depth-camera points to the colour
  /// camera's frame (ROS: the tf from the colour optical frame to the depth optical frame).
  std::vector<double> T_color_depth{0, 0, 0, 0, 0, 0, 1};
  /// With `camera: file`: the depth camera's model (camera_file is then the colour camera's).
  std::string depth_camera_file;

  template <class V>
  void visit(V& v) {
    v.param("enabled", enabled, "",
            "Reproject the depth image into the colour camera (for sensors whose images are not "
            "registered); the frames then carry the colour camera's intrinsics.");
    v.param("T_color_depth", T_color_depth, "m, quaternion",
            "Depth camera pose in the colour camera's frame: [tx, ty, tz, qx, qy, qz, qw].");
    v.param("depth_camera_file", depth_camera_file, "",
            "camera: file only: the depth camera's ROS camera-info .yaml / Open3D .json.");
  }
  std::string validate() const;
  Eigen::Isometry3d transform() const;  ///< T_color_depth (quaternion normalised)
};

/// What register() did to one image, for tests and diagnostics.
struct DepthRegistrationStats {
  std::size_t input_valid = 0;   ///< depth pixels with a measurement
  std::size_t output_valid = 0;  ///< colour pixels given a depth
  std::size_t occluded = 0;      ///< splats that lost the z-buffer to a nearer one
  std::size_t outside = 0;       ///< depth pixels that project outside the colour image
};

class DepthRegistration {
 public:
  /// `depth` and `color`: the two cameras' pinhole intrinsics (sizes included); InputError when
  /// either is unusable.
  DepthRegistration(const Intrinsics& depth, const Intrinsics& color,
                    const Eigen::Isometry3d& T_color_depth);

  /// The depth image (metres, of the depth camera's size; IoError naming `source` otherwise)
  /// reprojected into the colour camera's grid.
  DepthImage apply(const DepthImage& depth, const std::string& source,
                   DepthRegistrationStats* stats = nullptr) const;

  const Intrinsics& colorIntrinsics() const { return color_; }

 private:
  Intrinsics depth_, color_;
  Eigen::Matrix3d R_;
  Eigen::Vector3d t_;
};

}  // namespace mapfuse::io
