#pragma once
// TSDF mapper: a truncated signed distance volume with voxel hashing (Nießner et al., "Real-time
// 3D reconstruction at scale using voxel hashing", 2013): blocks of 8x8x8 voxels live in a hash
// map and are allocated only around observed surfaces, so memory follows the surface area, not
// the bounding box. Each frame is integrated projectively (Curless & Levoy 1996, as in
// KinectFusion): every voxel of a block near the surface is projected into the depth image and
// its running weighted mean of the truncated distance (and colour) is updated. The surface is
// extracted by marching cubes over the hashed blocks (Lorensen & Cline 1987).
#include <memory>
#include <string>

#include "mapfuse/core/params.hpp"
#include "mapfuse/mapping/mapper.hpp"

namespace mapfuse::mapping {

struct TsdfMapperParams {
  double voxel_size_m = 0.01;  ///< edge length of one voxel; a block is 8 voxels wide
  double truncation_m =
      0.04;                  ///< distances are clamped to ±truncation (the "band" around surfaces)
  double min_depth_m = 0.3;  ///< nearer depth readings are ignored (Kinect v1 minimum)
  double max_depth_m = 3.0;  ///< farther depth readings are ignored (noise grows with z²)
  double max_weight = 100.0;     ///< cap of a voxel's weight, so old observations fade slowly
  double min_weight = 1.0;       ///< voxels with less weight are left out of the extracted surface
  int allocation_stride_px = 4;  ///< pixels used to find the blocks to allocate (every n-th)
  /// Also mesh cubes with a corner at the truncation limit, unless a crossed edge runs from one
  /// limit to the other (false: skip every such cube, the conservative rule).
  bool mesh_truncated_corners = false;
  /// Depth-dependent band: with k > 0 a reading at depth z gets the band
  /// tau(z) = max(truncation_m, k * depth_noise * z^2) (k sigma of the sensor's axial
  /// noise); 0: the constant truncation_m.
  double truncation_noise_k = 0.0;
  double depth_noise = 0.0016;  ///< sensor noise sigma(z) = depth_noise * z^2
  /// Voxblox's weight drop-off behind the surface (Oleynikova et al. 2017): an observation's
  /// weight falls linearly from 1 at one voxel behind the surface to 0 at the band's end.
  bool behind_weight_dropoff = false;

  template <class V>
  void visit(V& v) {
    v.param("voxel_size_m", voxel_size_m, "m", "Edge length of one voxel (blocks are 8^3 voxels).");
    v.param("truncation_m", truncation_m, "m",
            "Truncation distance: signed distances are clamped to +-truncation_m.");
    v.param("min_depth_m", min_depth_m, "m", "Depth readings nearer than this are ignored.");
    v.param("max_depth_m", max_depth_m, "m", "Depth readings farther than this are ignored.");
    v.param("max_weight", max_weight, "", "Cap of a voxel's accumulated weight (1 per frame).");
    v.param("min_weight", min_weight, "",
            "Voxels with less weight are left out of the extracted surface.");
    v.param("allocation_stride_px", allocation_stride_px, "px",
            "Every n-th depth pixel (rows and columns) decides which blocks to allocate.");
    v.param("mesh_truncated_corners", mesh_truncated_corners, "",
            "Mesh cubes with a corner at the truncation limit too, unless a crossed edge jumps "
            "from +limit to -limit (false: skip them all). Closes holes where the band is thin "
            "(grazing views, small truncation_m) at the price of short skirts at silhouettes.");
    v.param("truncation_noise_k", truncation_noise_k, "",
            "Depth-dependent band: a reading at depth z gets max(truncation_m, k * sigma(z)) "
            "with sigma(z) = depth_noise * z^2; 0: the constant truncation_m.");
    v.param("depth_noise", depth_noise, "1/m",
            "Axial depth noise model sigma(z) = depth_noise * z^2 (Kinect v1: 1.6e-3).");
    v.param("behind_weight_dropoff", behind_weight_dropoff, "",
            "Voxblox's drop-off: an observation's weight falls linearly from 1 at one voxel "
            "behind the surface to 0 at the end of the band (false: weight 1 through the band).");
  }
  std::string validate() const;
};

class TsdfMapper final : public Mapper {
 public:
  using Params = TsdfMapperParams;
  explicit TsdfMapper(Params params);
  ~TsdfMapper() override;
  TsdfMapper(const TsdfMapper&) = delete;
  TsdfMapper& operator=(const TsdfMapper&) = delete;

  const Params& params() const { return params_; }
  /// Signed distance (metres) and weight of the voxel nearest to `p_world`; weight 0 where the
  /// volume holds nothing. For tests and diagnostics.
  std::pair<float, float> sample(const Eigen::Vector3d& p_world) const;
  /// Allocated blocks (of 512 voxels).
  std::size_t blockCount() const;

 protected:
  void doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) override;
  void doReset() override;
  PointCloudRGB doExtractPointCloud() const override;
  MapStats doStats() const override;
  TriangleMesh doExtractMesh() const override;
  std::vector<std::string> doNativeFormats() const override { return {".ply"}; }
  void doExportNative(const std::string& path, const std::string& extension) const override;

 private:
  struct Impl;
  Params params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::mapping
