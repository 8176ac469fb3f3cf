#pragma once
// Voxel mapper (DESIGN §1.9): back-projects each frame's depth at its pose and fuses the coloured
// points into a sparse voxel grid. Memory grows with the occupied voxels, never with the frames;
// the map is the set of voxel centroids with their mean (or latest) colour.
#include <cstdint>
#include <memory>
#include <string>

#include "mapfuse/core/params.hpp"
#include "mapfuse/mapping/mapper.hpp"

namespace mapfuse::mapping {

/// How a voxel's colour is combined from the points that fall into it.
enum class ColorMode { kMean, kLatest };

struct VoxelMapperParams {
  double leaf_size_m = 0.01;  ///< voxel edge length
  double min_depth_m = 0.3;   ///< nearer depth readings are ignored (Kinect v1 minimum)
  double max_depth_m = 4.0;   ///< farther depth readings are ignored (noise grows with z²)
  int pixel_stride = 1;       ///< use every n-th pixel in u and v
  ColorMode color_mode = ColorMode::kMean;
  int min_points_per_voxel = 1;  ///< voxels with fewer points are left out of the extracted cloud
  /// Edge-preserving depth average before back-projection: each depth reading becomes the mean
  /// of the readings in its (2r+1)² window that lie within smooth_max_diff of it (0: raw depth).
  int smooth_radius_px = 2;
  double smooth_max_diff_m = 0.005;      ///< neighbour tolerance: this ...
  double smooth_max_diff_per_m2 = 5e-3;  ///< ... plus this × z² (~3σ of Kinect v1 noise)

  template <class V>
  void visit(V& v) {
    v.param("leaf_size_m", leaf_size_m, "m", "Edge length of one voxel.");
    v.param("min_depth_m", min_depth_m, "m", "Depth readings nearer than this are ignored.");
    v.param("max_depth_m", max_depth_m, "m", "Depth readings farther than this are ignored.");
    v.param("pixel_stride", pixel_stride, "px",
            "Use every n-th depth pixel along rows and columns.");
    v.choice("color_mode", color_mode, {{"mean", ColorMode::kMean}, {"latest", ColorMode::kLatest}},
             "Voxel colour: running mean of all points, or the colour of the latest point.");
    v.param("min_points_per_voxel", min_points_per_voxel, "",
            "Voxels with fewer points are left out of the extracted map.");
    v.param("smooth_radius_px", smooth_radius_px, "px",
            "Depth readings are averaged with the neighbours of their (2r+1)^2 window that lie "
            "on the same surface (see smooth_max_diff_*) before back-projection; 0: raw depth.");
    v.param("smooth_max_diff_m", smooth_max_diff_m, "m",
            "Smoothing: a neighbour counts when its depth differs by at most this plus "
            "smooth_max_diff_per_m2 * z^2.");
    v.param("smooth_max_diff_per_m2", smooth_max_diff_per_m2, "1/m",
            "Smoothing: the depth-dependent part of the neighbour tolerance (5e-3: about 3 sigma "
            "of Kinect v1 axial noise and disparity quantisation).");
  }
  std::string validate() const;
};

/// Sparse voxel map in an open-addressing hash table keyed by the packed integer voxel
/// coordinates (21 bits per axis: ±10 km at 1 cm). Each voxel keeps the sum of its points'
/// offsets from the voxel corner (float, so precision does not depend on the distance from the
/// origin), the sum of their colours and their count.
class VoxelMapper final : public Mapper {
 public:
  using Params = VoxelMapperParams;
  explicit VoxelMapper(Params params);
  ~VoxelMapper() override;
  VoxelMapper(const VoxelMapper&) = delete;
  VoxelMapper& operator=(const VoxelMapper&) = delete;

  const Params& params() const { return params_; }

 protected:
  void doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) override;
  void doReset() override;
  PointCloudRGB doExtractPointCloud() const override;
  MapStats doStats() const override;
  bool doCanMerge(const Mapper& other) const override;
  void doMerge(const Mapper& other) override;
  bool doCanDeintegrate() const override;
  void doDeintegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) override;
  std::unique_ptr<Mapper> doSnapshot() const override;

 private:
  /// The frame's points at the pose, with their voxels, into the scratch list.
  void backProject(const Frame& frame, const Eigen::Isometry3d& T_world_camera);
  /// The scratch list into the voxels.
  void insertPoints();
  struct Impl;
  Params params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::mapping
