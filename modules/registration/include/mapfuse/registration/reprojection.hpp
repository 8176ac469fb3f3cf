#pragma once
// Motion from keypoint correspondences by their bearings (issue 3): a feature's direction is
// accurate at any range, its depth is not (Kinect v1: sigma_z = c z^2, 2.6 cm steps at 3 m), so
// instead of the 3D-3D least squares of ransac.hpp (depth error at full weight along the ray)
// each correspondence gives a reprojection residual in pixels and an inverse-depth residual with
// the sensor's noise (sigma_(1/z) = c, constant for a disparity sensor), in both directions, with
// a Huber kernel: the RGB-D motion-only bundle adjustment of ORB-SLAM2 in spirit (its virtual
// right-camera coordinate u - bf/z is an inverse-depth residual too).
//
// Camera model: the points are the keypoints as the front-end lifted them (a colour pixel mapped
// into the depth image, depth looked up there, back-projected with the depth intrinsics), so a
// point's bearing is its own direction and its pixel fx x/z + cx in the depth camera. Only the
// focal lengths enter the residuals.
#include <cstddef>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/se3.hpp"

namespace mapfuse {

/// One keypoint correspondence: the lifted points in the target and source camera frames (m).
struct FeatureCorrespondence {
  Eigen::Vector3f target = Eigen::Vector3f::Zero();
  Eigen::Vector3f source = Eigen::Vector3f::Zero();
};

/// Keypoint correspondences and the noise model they are weighed with (see reprojection.hpp).
struct FeatureConstraints {
  std::vector<FeatureCorrespondence> pairs;
  double fx = 0.0, fy = 0.0;    ///< focal lengths of the camera the points are in, px
  double pixel_sigma_px = 1.0;  ///< keypoint position noise, px
  double depth_noise = 1.6e-3;  ///< sigma_z = depth_noise z^2, i.e. sigma_(1/z), 1/m
  double huber = 2.7955;        ///< Huber threshold on the normalised residual (sqrt 7.815)
  bool empty() const { return pairs.empty(); }
};

namespace registration {

/// Gauss-Newton system of the feature cost at T (left perturbation Exp(delta) T, delta = (rho,
/// phi), the convention of fast_gicp's kernels). Residuals are normalised by their sigmas, so
/// H is an information matrix in these units; Huber weights are applied (IRLS).
struct FeatureLinearization {
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();  ///< J^T W r
  double cost = 0.0;              ///< sum of Huber-weighted squared normalised residuals
  std::size_t residuals = 0;      ///< 3-vectors used (two per pair with valid depths)
  std::size_t inliers = 0;        ///< of those, within the Huber threshold
};

FeatureLinearization linearizeFeatures(const FeatureConstraints& features,
                                       const Eigen::Isometry3d& T_target_source);

/// The normalised residual of one direction: a point `measured` in its own camera frame and the
/// other frame's point mapped into that frame (`predicted`): (fx (x/z - x'/z'), fy (...)) /
/// sigma_px and (1/z - 1/z') / depth_noise. false when a depth is not positive.
bool featureResidual(const FeatureConstraints& features, const Eigen::Vector3d& predicted,
                     const Eigen::Vector3d& measured, Eigen::Vector3d& residual);

/// Minimises the feature cost from T (Gauss-Newton, at most `iterations`); T is replaced by the
/// result. Returns false (T untouched) with fewer than 3 usable pairs or a singular system.
/// `information` (optional) gets the Hessian at the solution in core's right tangent.
bool refineByReprojection(const FeatureConstraints& features, Eigen::Isometry3d& T_target_source,
                          int iterations = 10, Matrix6d* information = nullptr);

}  // namespace registration
}  // namespace mapfuse
