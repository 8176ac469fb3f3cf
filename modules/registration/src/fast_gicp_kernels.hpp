#pragma once
// Internal: the kernels of fast_gicp, exposed for the oracle tests and micro-benchmarks.
#include <cstddef>

#include <Eigen/Geometry>

#include "grid_cloud.hpp"

namespace mapfuse::registration::detail {

struct GicpLinearization {
  Matrix6d H = Matrix6d::Zero();  ///< Gauss-Newton Hessian, left perturbation Exp(δ)·T, (ρ, φ)
  Vector6d b = Vector6d::Zero();  ///< gradient
  double cost = 0.0;              ///< sum of Mahalanobis squared residuals
  std::size_t pairs = 0;          ///< associated pairs (within max distance)
  std::size_t inliers = 0;        ///< pairs within the inlier distance
  double inlier_sq_m2 = 0.0;      ///< sum of their squared distances
};

struct LinearizeOptions {
  int source_step = 1;      ///< every n-th source point
  int window = 1;           ///< association window, cells
  float max_d2 = 0.01f;     ///< squared max correspondence distance
  float inlier_d2 = 4e-4f;  ///< squared inlier distance
  int threads = 1;
  /// Variance along the viewing ray added to each covariance: depth_variance * z^4 (covariance
  /// units, i.e. voxel edges squared); 0 = none.
  float depth_variance = 0.f;
};

/// GICP cost of T_target_source linearised at T: for each associated pair (q, p),
/// r = q - T p, M = (C_q + R C_p R^T)^-1, cost r^T M r, J = dr/dδ = [-I, [T p]x].
GicpLinearization linearizeGicp(const GridCloud& target, const GridCloud& source,
                                const Eigen::Isometry3d& T, const LinearizeOptions& options);

/// Applies a left update: T <- Exp(δ)·T with the decoupled exponential (ρ, φ).
Eigen::Isometry3d applyLeftUpdate(const Eigen::Isometry3d& T, const Vector6d& delta);

/// Converts a Hessian in the left tangent at T to core's right tangent (T·Exp(δ)).
Matrix6d leftToRightInformation(const Matrix6d& H_left, const Eigen::Isometry3d& T);

}  // namespace mapfuse::registration::detail
