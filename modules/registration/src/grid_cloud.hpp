#pragma once
// Internal: a voxel-downsampled cloud of one depth image that remembers the image grid.
// Every occupied voxel keeps its centroid; every grid cell (a pixel_stride x pixel_stride block
// of the depth image) keeps the voxel its pixel fell into. The grid gives refiners what a
// kd-tree would, without building one: neighbourhoods for covariances (computeGridCovariances)
// and projective data association (associateProjective).
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/registration/depth_cloud.hpp"
#include "mapfuse/registration/result.hpp"

namespace mapfuse::registration::detail {

struct GridCloud {
  std::vector<Eigen::Vector3f> points;  ///< voxel centroids, camera frame, m
  /// Unit, towards the camera; zero where the neighbourhood gives no plane. The GICP covariance
  /// of point i is I - (1 - plane_epsilon) n n^T (see covariance()), so only normals are stored.
  std::vector<Eigen::Vector3f> normals;
  float plane_epsilon = 1e-3f;
  int grid_w = 0, grid_h = 0, stride = 1;
  std::vector<std::int32_t> grid;  ///< grid_w * grid_h point indices, -1 for none
  float fx = 0, fy = 0, cx = 0, cy = 0;
  float voxel_m = 0.02f;

  /// Plane-regularised covariance (Segal 2009): eigenvalues (eps, 1, 1), identity without a normal.
  Eigen::Matrix3f covariance(std::size_t i) const {
    return Eigen::Matrix3f::Identity() -
           (1.0f - plane_epsilon) * normals[i] * normals[i].transpose();
  }
  std::int32_t cell(int cu, int cv) const {
    return grid[static_cast<std::size_t>(cv) * grid_w + cu];
  }
  /// Grid cell of a camera-frame point, false when behind the camera or outside the image.
  bool cellOf(const Eigen::Vector3f& p, int& cu, int& cv) const {
    if (p.z() <= 0.f) return false;
    const float u = fx * p.x() / p.z() + cx, v = fy * p.y() / p.z() + cy;
    if (!(u >= 0.f && v >= 0.f)) return false;
    cu = static_cast<int>(u) / stride;
    cv = static_cast<int>(v) / stride;
    return cu < grid_w && cv < grid_h;
  }
};

/// Back-projects every pixel_stride-th valid pixel and keeps one centroid per voxel, in the
/// order the voxels are first met in a raster scan (deterministic).
GridCloud voxelizeDepth(const DepthImage& depth, const Intrinsics& K, const DepthCloudParams& p);

/// The same into `out`, overwriting every field but keeping its vectors' storage, so a cloud
/// recycled for the next frame costs no allocation once its buffers are large enough. The voxel
/// hash table and the per-voxel counts are a workspace of the calling thread (thread_local, kept
/// between calls, used only during one call), so concurrent calls on different threads are safe.
void voxelizeDepth(const DepthImage& depth, const Intrinsics& K, const DepthCloudParams& p,
                   GridCloud& out);

/// Covariance of each point from its image-grid neighbourhood: the voxels met at (2w+1)^2 grid
/// samples spaced about one voxel apart at the point's depth, within `gate_voxels` voxels in 3D.
/// Regularised as in GICP (Segal 2009): eigenvalues replaced by (1, 1, plane_epsilon); normals
/// are the smallest eigenvector. Points with fewer than 5 neighbours get no normal (identity).
/// `spacing_voxels` is the distance between grid samples in voxels at the point's depth.
void computeGridCovariances(GridCloud& cloud, int window, float gate_voxels, float plane_epsilon,
                            float spacing_voxels = 1.0f);

/// The nearest point of `target` among the voxels in the (2w+1)^2 grid cells around the
/// projection of p (target frame); -1 when none is within sqrt(max_d2). d2 gets its distance^2.
inline std::int32_t associateProjective(const GridCloud& target, const Eigen::Vector3f& p,
                                        int window, float max_d2, float& d2) {
  int cu, cv;
  if (!target.cellOf(p, cu, cv)) return -1;
  std::int32_t best = -1, last = -1;
  float best_d2 = max_d2;
  const int u0 = cu > window ? cu - window : 0,
            u1 = cu + window < target.grid_w ? cu + window : target.grid_w - 1;
  const int v0 = cv > window ? cv - window : 0,
            v1 = cv + window < target.grid_h ? cv + window : target.grid_h - 1;
  for (int v = v0; v <= v1; ++v) {
    const std::int32_t* row = target.grid.data() + static_cast<std::size_t>(v) * target.grid_w;
    for (int u = u0; u <= u1; ++u) {
      const std::int32_t j = row[u];
      if (j < 0 || j == last) continue;
      last = j;
      const float dj = (target.points[static_cast<std::size_t>(j)] - p).squaredNorm();
      if (dj < best_d2 || (dj == best_d2 && best >= 0 && j < best)) {
        best_d2 = dj;
        best = j;
      }
    }
  }
  d2 = best_d2;
  return best;
}

/// Point-to-plane information of T_target_source at the solution (right perturbation, translation
/// first): sum of J^T J over inlier pairs (projective association, distance < inlier_m), J the
/// derivative of n^T (T p - q), divided by the residual variance (at least (1 mm)^2).
Matrix6d pointToPlaneInformation(const GridCloud& target, const GridCloud& source,
                                 const Eigen::Isometry3d& T_target_source, float inlier_m,
                                 int window, std::size_t& inliers, double& rmse_m);

/// The part of a PCL refiner's result that follows its align(): information matrix, inliers,
/// fitness and status at r.T_target_source (r.converged and r.iterations already set).
/// `engine` names the refiner in the message ("PCL GICP").
void finishPclRefinement(RegistrationResult& r, const GridCloud& target, const GridCloud& source,
                         double inlier_distance_m, const char* engine);

}  // namespace mapfuse::registration::detail

namespace mapfuse::registration::detail {

/// voxelizeDepth + computeGridCovariances(window 2, gate 3 voxels, epsilon 1e-3); status
/// kNoDepth when fewer than min_points voxels are occupied.
GridCloud makeGridCloud(const DepthImage& depth, const Intrinsics& K, const DepthCloudParams& p,
                        RegistrationStatus& status);

}  // namespace mapfuse::registration::detail
