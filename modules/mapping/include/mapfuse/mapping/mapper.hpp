#pragma once
// Mapper: fuses frames at given poses into a map (DESIGN §1.9). Kernels are templates inside the
// implementation; the only virtual calls are here, once per frame.
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/mapping/map_geometry.hpp"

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

  /// The map as a triangle mesh (tsdf); empty for kinds without one.
  mapping::TriangleMesh extractMesh() const { return doExtractMesh(); }
  /// The map as coloured cubes (octomap leaves); empty for kinds without cells of their own.
  mapping::VoxelSet extractVoxels() const { return doExtractVoxels(); }
  /// Extensions exportNative() understands, e.g. {".ot", ".bt"}; empty when the kind has no
  /// format of its own (its point cloud goes through the pipeline's exporter).
  std::vector<std::string> nativeFormats() const { return doNativeFormats(); }
  /// Writes the map in its own format, chosen by the extension of `path` (octomap: .ot colour
  /// octree, .bt occupancy; tsdf: .ply coloured mesh), atomically. Throws ConfigError for an
  /// extension the kind does not write (naming the valid ones), IoError when writing fails.
  void exportNative(const std::string& path) const;
  /// Forgets the map and integrates `keyframes` again at the poses `T_world_keyframe` gives
  /// (after the fuser or a loop closure moved them); the images are the stored ones, nothing is
  /// re-read. Frames are integrated in order.
  void rebuild(const std::vector<Keyframe>& keyframes,
               const std::function<Eigen::Isometry3d(const Keyframe&)>& T_world_keyframe);

  /// True when deintegrate() can take a frame back out (voxel in mean colour mode). TSDF and
  /// OctoMap cannot: their voxels keep a clamped weight or log-odds and a running colour, not
  /// sums, so a frame's share is lost once integrated (they are rebuilt instead).
  bool canDeintegrate() const { return doCanDeintegrate(); }
  /// Takes a frame integrated at `T_world_camera` (the same pose, bit for bit) back out of the
  /// map, so it can be integrated again at a corrected pose without rebuilding the map. Throws
  /// ConfigError unless canDeintegrate().
  void deintegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera);

  /// True when merge(other) is possible: `other` is the same kind with the same parameters and
  /// the kind can add another map into its own (voxel, in mean colour mode).
  bool canMerge(const Mapper& other) const { return &other != this && doCanMerge(other); }
  /// Adds `other`'s map into this one, as if its frames had been integrated here after this
  /// map's (the same voxels, counts and sums up to float rounding): the server builds the fused
  /// map from the robots' own maps instead of integrating every keyframe twice. Throws
  /// ConfigError unless canMerge(other).
  void merge(const Mapper& other);

  /// A frozen copy of the map whose extractPointCloud() gives what this one's gives now, cheap to
  /// take (voxel: its occupied voxels copied, without the sort and the conversion), for the live
  /// server to extract and write on another thread while this map goes on. Null when the kind
  /// has none (extract here then). The copy only extracts: integrating into it is an error.
  std::unique_ptr<Mapper> snapshot() const { return doSnapshot(); }

 protected:
  virtual void doIntegrate(const Frame& frame, const Eigen::Isometry3d& T_world_camera) = 0;
  virtual void doReset() = 0;
  virtual PointCloudRGB doExtractPointCloud() const = 0;
  virtual MapStats doStats() const = 0;
  virtual mapping::TriangleMesh doExtractMesh() const { return {}; }
  virtual mapping::VoxelSet doExtractVoxels() const { return {}; }
  virtual std::vector<std::string> doNativeFormats() const { return {}; }
  virtual bool doCanMerge(const Mapper& /*other*/) const { return false; }
  virtual bool doCanDeintegrate() const { return false; }
  /// Called only when doCanDeintegrate(), with the pose integrate() passed to doIntegrate().
  virtual void doDeintegrate(const Frame& /*frame*/, const Eigen::Isometry3d& /*T*/) {}
  /// Called only when doCanMerge(other).
  virtual void doMerge(const Mapper& /*other*/) {}
  virtual std::unique_ptr<Mapper> doSnapshot() const { return nullptr; }
  /// Called with an extension from doNativeFormats() (lower case).
  virtual void doExportNative(const std::string& path, const std::string& extension) const;
  StageTimes& mutableTimes() { return times_; }

 private:
  StageTimes times_;
};

}  // namespace mapfuse
