#pragma once
// Map kinds beyond a point cloud, in core types only (no PCL, no VTK): a coloured triangle mesh
// (TSDF surface) and a set of coloured cubes (octree leaves). The render module draws the same
// data through render::SnapshotScene.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mapfuse/core/point_cloud.hpp"

namespace mapfuse::mapping {

/// An indexed triangle mesh: vertices (with colours, optional normals) and counter-clockwise
/// triangles seen from outside (the side the cameras saw).
struct TriangleMesh {
  PointCloudRGB vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  bool empty() const { return triangles.empty(); }
};

/// Axis-aligned cubes: centre, colour and edge length of each (octree leaves differ in size).
struct VoxelSet {
  PointCloudRGB centres;
  std::vector<float> sizes_m;  ///< same size as centres.points

  bool empty() const { return centres.empty(); }
};

/// Writes a binary little-endian PLY with vertex x y z red green blue and face vertex_indices,
/// atomically. Throws IoError naming the file.
void writeMeshPly(const TriangleMesh& mesh, const std::string& path);

/// Reads a PLY holding a mesh or only points (then `triangles` is empty). Vertices without
/// colour get white. Throws IoError naming the file when it is missing, malformed or has no x/y/z.
TriangleMesh readMeshPly(const std::string& path);

}  // namespace mapfuse::mapping
