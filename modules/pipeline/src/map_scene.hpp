#pragma once
// What a snapshot shows of a map: its mesh (tsdf), its cells (octomap) or its points (voxel).
#include "mapfuse/mapping/mapper.hpp"
#include "mapfuse/render/scene.hpp"

namespace mapfuse {

inline render::SnapshotScene snapshotSceneOf(const Mapper& mapper, const PointCloudRGB& points) {
  render::SnapshotScene s;
  mapping::TriangleMesh mesh = mapper.extractMesh();
  if (!mesh.empty()) {
    s.mesh_vertices = std::move(mesh.vertices);
    s.triangles = std::move(mesh.triangles);
    return s;
  }
  mapping::VoxelSet cells = mapper.extractVoxels();
  if (!cells.empty()) {
    s.cube_centres = std::move(cells.centres);
    s.cube_sizes_m = std::move(cells.sizes_m);
    return s;
  }
  s.points = points;
  return s;
}

}  // namespace mapfuse
