#pragma once
// OctoMap mapper (Hornung et al., "OctoMap: an efficient probabilistic 3D mapping framework based
// on octrees", Autonomous Robots 2013): each frame's depth is back-projected at its pose and
// inserted as rays from the camera centre, so cells along a ray become more likely free and the
// end cell more likely occupied (log-odds, clamped). Leaves carry colour (ColorOcTree). Exports
// .ot (colour octree) and .bt (occupancy only), which octovis and the OctoMap tools read.
#include <memory>
#include <string>

#include "mapfuse/core/params.hpp"
#include "mapfuse/mapping/mapper.hpp"

namespace mapfuse::mapping {

struct OctomapMapperParams {
  double resolution_m = 0.05;        ///< edge length of the finest leaf
  double min_depth_m = 0.3;          ///< nearer depth readings are ignored
  double max_range_m = 4.0;          ///< rays are cut here: free space only, no occupied end cell
  int pixel_stride = 4;              ///< use every n-th pixel in u and v
  double prob_hit = 0.7;             ///< occupancy probability of a ray's end cell per observation
  double prob_miss = 0.4;            ///< occupancy probability of a traversed cell per observation
  double clamping_min = 0.1192;      ///< lower clamp of a cell's probability (OctoMap default)
  double clamping_max = 0.971;       ///< upper clamp of a cell's probability (OctoMap default)
  double occupancy_threshold = 0.5;  ///< cells above this probability are occupied
  bool discretize = true;            ///< one ray per end cell of a frame (much faster, same map)

  template <class V>
  void visit(V& v) {
    v.param("resolution_m", resolution_m, "m", "Edge length of the finest octree leaf.");
    v.param("min_depth_m", min_depth_m, "m", "Depth readings nearer than this are ignored.");
    v.param("max_range_m", max_range_m, "m",
            "Rays longer than this are cut: free space up to here, no occupied end cell.");
    v.param("pixel_stride", pixel_stride, "px",
            "Use every n-th depth pixel along rows and columns.");
    v.param("prob_hit", prob_hit, "", "Occupancy probability for a ray's end cell (> 0.5).");
    v.param("prob_miss", prob_miss, "", "Occupancy probability for a traversed cell (< 0.5).");
    v.param("clamping_min", clamping_min, "", "Lower clamp of a cell's occupancy probability.");
    v.param("clamping_max", clamping_max, "", "Upper clamp of a cell's occupancy probability.");
    v.param("occupancy_threshold", occupancy_threshold, "",
            "Cells with a probability above this are occupied.");
    v.param("discretize", discretize, "",
            "Insert one ray per distinct end cell of a frame (OctoMap's discretize mode).");
  }
  std::string validate() const;
};

/// Whether a point is known occupied, known free, or unknown in an octree map.
enum class Occupancy { kUnknown, kFree, kOccupied };

class OctomapMapper final : public Mapper {
 public:
  using Params = OctomapMapperParams;
  explicit OctomapMapper(Params params);
  ~OctomapMapper() override;
  OctomapMapper(const OctomapMapper&) = delete;
  OctomapMapper& operator=(const OctomapMapper&) = delete;

  const Params& params() const { return params_; }
  /// The state of the leaf that contains `p_world` (tests, planners).
  Occupancy occupancy(const Eigen::Vector3d& p_world) const;

 protected:
  void doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) override;
  void doReset() override;
  PointCloudRGB doExtractPointCloud() const override;
  MapStats doStats() const override;
  VoxelSet doExtractVoxels() const override;
  std::vector<std::string> doNativeFormats() const override { return {".ot", ".bt"}; }
  void doExportNative(const std::string& path, const std::string& extension) const override;

 private:
  struct Impl;
  Params params_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::mapping
