// Marching cubes over the hashed TSDF blocks. The case tables are Lorensen & Cline's as tabulated
// by P. Bourke ("Polygonising a scalar field", 1994); PCL ships them in marching_cubes.h, used
// here for the tables only.
#include <pcl/surface/marching_cubes.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "tsdf_volume.hpp"

namespace mapfuse::mapping::detail {

namespace {

// Bourke's corner numbering: corners 0-3 go round the z = 0 face, 4-7 the z = 1 face.
constexpr int kCorner[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                               {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
constexpr int kEdge[12][2] = {{0, 1}, {1, 2}, {2, 3}, {3, 0}, {4, 5}, {5, 6},
                              {6, 7}, {7, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

/// An edge of the global lattice: its lower corner (voxel coordinates, 20 bits each) and axis.
std::uint64_t edgeKey(std::int64_t x, std::int64_t y, std::int64_t z, int axis) {
  constexpr std::int64_t off = std::int64_t{1} << 19;
  return (static_cast<std::uint64_t>(x + off) << 42) | (static_cast<std::uint64_t>(y + off) << 22) |
         (static_cast<std::uint64_t>(z + off) << 2) | static_cast<std::uint64_t>(axis);
}

/// |tsdf| at or beyond this is the truncation limit (the stored value is clamped to ±1).
constexpr float kTruncated = 0.999f;

/// Whether a crossed edge of the cube runs from one truncation limit to the other: no surface
/// lies between (the back of a thin object, a depth discontinuity), only a jump.
bool jumpsThroughTruncation(const TsdfVoxel* const* c, int edges) {
  for (int e = 0; e < 12; ++e) {
    if (!(edges & (1 << e))) continue;
    if (std::abs(c[kEdge[e][0]]->tsdf) >= kTruncated &&
        std::abs(c[kEdge[e][1]]->tsdf) >= kTruncated)
      return true;
  }
  return false;
}

}  // namespace

TriangleMesh extractMesh(const TsdfVolume& volume, float min_weight, bool truncated_corners) {
  // Blocks in key order: the mesh is the same whatever order the frames allocated them in.
  std::vector<std::pair<std::uint64_t, const TsdfBlock*>> order;
  order.reserve(volume.blocks.size());
  for (const auto& b : volume.blocks) order.emplace_back(packBlockKey(b.bx, b.by, b.bz), &b);
  std::sort(order.begin(), order.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });

  TriangleMesh mesh;
  KeyIndexMap edge_vertex(volume.blocks.size() * 64);
  const float vs = static_cast<float>(volume.voxel_size_m);
  const float w_min = std::max(min_weight, 1e-6f);  // weight 0 = never observed

  for (const auto& [key, block] : order) {
    (void)key;
    // The block and its 7 neighbours in +x, +y, +z (the cubes of the last layer reach into them).
    const TsdfBlock* nb[8];
    for (int i = 0; i < 8; ++i)
      nb[i] = (i == 0) ? block
                       : volume.find(block->bx + (i & 1), block->by + ((i >> 1) & 1),
                                     block->bz + ((i >> 2) & 1));
    const std::int64_t gx0 = std::int64_t{block->bx} * kBlockSide;
    const std::int64_t gy0 = std::int64_t{block->by} * kBlockSide;
    const std::int64_t gz0 = std::int64_t{block->bz} * kBlockSide;

    for (int z = 0; z < kBlockSide; ++z)
      for (int y = 0; y < kBlockSide; ++y)
        for (int x = 0; x < kBlockSide; ++x) {
          const TsdfVoxel* c[8];
          int cube = 0;
          bool usable = true;
          for (int i = 0; i < 8 && usable; ++i) {
            const int cx = x + kCorner[i][0], cy = y + kCorner[i][1], cz = z + kCorner[i][2];
            const int which = (cx >> 3) | ((cy >> 3) << 1) | ((cz >> 3) << 2);
            const TsdfBlock* b = nb[which];
            if (!b) {
              usable = false;
              break;
            }
            c[i] = &b->voxels[voxelIndex(cx & 7, cy & 7, cz & 7)];
            // Unobserved corners, and corners at the truncation limit (a jump from +1 to -1 is
            // the back of a thin object or a depth discontinuity, not a surface).
            if (c[i]->weight < w_min) usable = false;
            if (!truncated_corners && std::abs(c[i]->tsdf) >= kTruncated) usable = false;
            if (c[i]->tsdf < 0.0f) cube |= 1 << i;
          }
          if (!usable) continue;
          const int edges = pcl::edgeTable[cube];
          if (edges == 0) continue;
          if (truncated_corners && jumpsThroughTruncation(c, edges)) continue;
          std::uint32_t vid[12];
          for (int e = 0; e < 12; ++e) {
            if (!(edges & (1 << e))) continue;
            const int a = kEdge[e][0], b = kEdge[e][1];
            const int lo = kCorner[a][0] + kCorner[a][1] + kCorner[a][2] <=
                                   kCorner[b][0] + kCorner[b][1] + kCorner[b][2]
                               ? a
                               : b;
            const int axis =
                kCorner[a][0] != kCorner[b][0] ? 0 : (kCorner[a][1] != kCorner[b][1] ? 1 : 2);
            const std::uint64_t ek = edgeKey(gx0 + x + kCorner[lo][0], gy0 + y + kCorner[lo][1],
                                             gz0 + z + kCorner[lo][2], axis);
            bool inserted = false;
            const auto next = static_cast<std::uint32_t>(mesh.vertices.points.size());
            vid[e] = edge_vertex.findOrInsert(ek, next, inserted);
            if (!inserted) continue;
            const float fa = c[a]->tsdf, fb = c[b]->tsdf;
            const float t = fa / (fa - fb);  // signs differ, so fa - fb != 0
            const Eigen::Vector3f pa(static_cast<float>(gx0 + x + kCorner[a][0]),
                                     static_cast<float>(gy0 + y + kCorner[a][1]),
                                     static_cast<float>(gz0 + z + kCorner[a][2]));
            const Eigen::Vector3f pb(static_cast<float>(gx0 + x + kCorner[b][0]),
                                     static_cast<float>(gy0 + y + kCorner[b][1]),
                                     static_cast<float>(gz0 + z + kCorner[b][2]));
            mesh.vertices.points.push_back((pa + t * (pb - pa)) * vs);
            std::array<std::uint8_t, 3> rgb;
            for (int k = 0; k < 3; ++k)
              rgb[k] = static_cast<std::uint8_t>(c[a]->rgb[k] + t * (c[b]->rgb[k] - c[a]->rgb[k]) +
                                                 0.5f);
            mesh.vertices.colors.push_back(rgb);
          }
          const int* tri = pcl::triTable[cube];
          for (int i = 0; tri[i] != -1; i += 3) {
            // Bourke's triangles are clockwise seen from the positive side; the positive side
            // (free space) is where the cameras were, so the order is swapped.
            const std::array<std::uint32_t, 3> t{vid[tri[i]], vid[tri[i + 2]], vid[tri[i + 1]]};
            if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
            mesh.triangles.push_back(t);
          }
        }
  }

  // Vertex normals: area-weighted sums of the adjacent faces' normals.
  auto& normals = mesh.vertices.normals;
  normals.assign(mesh.vertices.points.size(), Eigen::Vector3f::Zero());
  const auto& P = mesh.vertices.points;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f n = (P[t[1]] - P[t[0]]).cross(P[t[2]] - P[t[0]]);
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;
  }
  for (auto& n : normals) {
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
  }
  return mesh;
}

}  // namespace mapfuse::mapping::detail
