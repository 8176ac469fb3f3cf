#pragma once
// Mapper: fuses frames at given poses into a map (DESIGN §1.9). Kernels are templates inside the
// implementation; the only virtual calls are here, once per frame.
#include <cstddef>
#include <string>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse {

/// What a mapper reports about itself (for report.json).
struct MapStats {
  std::size_t frames_integrated = 0;
  std::size_t points_inserted = 0;  ///< valid depth pixels turned into points
  std::size_t cells = 0;            ///< occupied voxels (or octree leaves, mesh vertices)
  std::size_t memory_bytes = 0;     ///< approximate memory held by the map
};

class Mapper {
 public:
  static constexpr const char* kInterfaceName = "mapper";
  virtual ~Mapper() = default;

  /// Integrates one frame seen from T_world_camera. Throws InputError on an invalid pose or a
  /// frame without depth; records per-stage times in times() ("cloud_creation", "voxel_insert").
  void integrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera);
  /// Forgets everything (re-build after the fuser changes poses).
  void reset() { doReset(); }
  /// The map as a coloured point cloud (voxel centroids, surface points, ...).
  PointCloudRGB extractPointCloud() const { return doExtractPointCloud(); }
  MapStats stats() const { return doStats(); }
  const StageTimes& times() const { return times_; }

 protected:
  virtual void doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) = 0;
  virtual void doReset() = 0;
  virtual PointCloudRGB doExtractPointCloud() const = 0;
  virtual MapStats doStats() const = 0;
  StageTimes& mutableTimes() { return times_; }

 private:
  StageTimes times_;
};

}  // namespace mapfuse
