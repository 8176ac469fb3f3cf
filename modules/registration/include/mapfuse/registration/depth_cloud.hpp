#pragma once
// How refiners turn a depth image into a cloud: a voxel grid over back-projected pixels (the
// centroid of each occupied voxel), shared by gicp, icp and fast_gicp so that they all work on
// the same points.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mapfuse/core/image.hpp"
#include "mapfuse/core/intrinsics.hpp"

#include "mapfuse/core/params.hpp"

namespace mapfuse::registration {

struct DepthCloudParams {
  double voxel_m = 0.02;  ///< voxel edge; one point (the centroid) per occupied voxel
  int pixel_stride =
      2;  ///< use every n-th pixel in u and v (2 keeps >1 pixel per 2 cm voxel to 4 m)
  double min_depth_m = 0.3;  ///< ignore depth below this
  double max_depth_m = 5.0;  ///< ignore depth beyond this (Kinect v1 noise grows with z^2)
  int min_points = 100;      ///< fewer voxels: status no_depth

  template <class V>
  void visit(V& v) {
    v.param("voxel_m", voxel_m, "m", "Voxel edge of the downsampled cloud.");
    v.param("pixel_stride", pixel_stride, "px", "Use every n-th depth pixel in u and v.");
    v.param("min_depth_m", min_depth_m, "m", "Ignore depth below this.");
    v.param("max_depth_m", max_depth_m, "m", "Ignore depth beyond this.");
    v.param("min_points", min_points, "", "Fewer cloud points is status no_depth.");
  }
  std::string validate() const;
};

/// The points a refiner with these params works on: one centroid per occupied voxel, in the order
/// voxels are first met in a raster scan (benchmarks hand the same cloud to other libraries).
std::vector<Eigen::Vector3f> voxelCloud(const DepthImage& depth, const Intrinsics& K,
                                        const DepthCloudParams& params);

}  // namespace mapfuse::registration
