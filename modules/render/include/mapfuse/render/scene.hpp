#pragma once
// Snapshots of every map kind in the same views as renderSnapshot(map, ...): coloured points, a
// shaded triangle mesh with vertex colours (TSDF surface), and cubes (octree leaves). The camera,
// up axis and framing are chosen from all the geometry together, exactly as for a point map, so
// snapshots of different map kinds of one scene line up.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/render/snapshot.hpp"

namespace mapfuse::render {

struct SnapshotScene {
  PointCloudRGB points;  ///< drawn as points (options.point_size_px)
  /// A triangle mesh: vertices with colours (and optional normals), triangles index them.
  PointCloudRGB mesh_vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  /// Axis-aligned cubes: centres with colours and one edge length each.
  PointCloudRGB cube_centres;
  std::vector<float> cube_sizes_m;

  /// "" when consistent, otherwise what is wrong (index out of range, size mismatch).
  std::string validate() const;
};

/// Renders the scene and the trajectories off-screen and writes a PNG atomically. Errors as for
/// renderSnapshot(map, ...), plus InputError for an inconsistent scene.
void renderSnapshot(const SnapshotScene& scene, const std::vector<TrajectoryOverlay>& trajs,
                    const SnapshotOptions& options, const std::string& png_path);

}  // namespace mapfuse::render
