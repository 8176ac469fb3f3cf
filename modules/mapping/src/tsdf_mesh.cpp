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

/// Blocks in key order: the mesh is the same whatever order the frames allocated them in.
std::vector<const TsdfBlock*> blocksInKeyOrder(const TsdfVolume& volume) {
  std::vector<std::pair<std::uint64_t, const TsdfBlock*>> order;
  order.reserve(volume.blocks.size());
  for (const auto& b : volume.blocks) order.emplace_back(packBlockKey(b.bx, b.by, b.bz), &b);
  std::sort(order.begin(), order.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<const TsdfBlock*> blocks;
  blocks.reserve(order.size());
  for (const auto& kb : order) blocks.push_back(kb.second);
  return blocks;
}

/// Vertex normals: area-weighted sums of the adjacent faces' normals.
void addVertexNormals(TriangleMesh& mesh) {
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
}

/// Marching cubes block by block; a vertex on a lattice edge shared by several cubes is made
/// once.
class CubeMesher {
 public:
  CubeMesher(const TsdfVolume& volume, float min_weight, bool truncated_corners)
      : volume_(volume),
        edge_vertex_(volume.blocks.size() * 64),
        vs_(static_cast<float>(volume.voxel_size_m)),
        w_min_(std::max(min_weight, 1e-6f)),  // weight 0 = never observed
        truncated_corners_(truncated_corners) {}

  /// Every cube whose lower corner lies in `block`.
  void addBlock(const TsdfBlock& block) {
    // The block and its 7 neighbours in +x, +y, +z (the cubes of the last layer reach into them).
    for (int i = 0; i < 8; ++i)
      nb_[i] = (i == 0) ? &block
                        : volume_.find(block.bx + (i & 1), block.by + ((i >> 1) & 1),
                                       block.bz + ((i >> 2) & 1));
    g0_[0] = std::int64_t{block.bx} * kBlockSide;
    g0_[1] = std::int64_t{block.by} * kBlockSide;
    g0_[2] = std::int64_t{block.bz} * kBlockSide;
    for (int z = 0; z < kBlockSide; ++z)
      for (int y = 0; y < kBlockSide; ++y)
        for (int x = 0; x < kBlockSide; ++x) addCube(x, y, z);
  }

  TriangleMesh take() { return std::move(mesh_); }

 private:
  /// The cube's 8 corners into c and its case (bit i: corner i inside); false when a corner is
  /// missing, unobserved, or (without truncated_corners) at the truncation limit.
  bool corners(int x, int y, int z, const TsdfVoxel** c, int& cube) const {
    cube = 0;
    for (int i = 0; i < 8; ++i) {
      const int cx = x + kCorner[i][0], cy = y + kCorner[i][1], cz = z + kCorner[i][2];
      const int which = (cx >> 3) | ((cy >> 3) << 1) | ((cz >> 3) << 2);
      const TsdfBlock* b = nb_[which];
      if (!b) return false;
      c[i] = &b->voxels[voxelIndex(cx & 7, cy & 7, cz & 7)];
      // Unobserved corners, and corners at the truncation limit (a jump from +1 to -1 is
      // the back of a thin object or a depth discontinuity, not a surface).
      bool usable = true;
      if (c[i]->weight < w_min_) usable = false;
      if (!truncated_corners_ && std::abs(c[i]->tsdf) >= kTruncated) usable = false;
      if (c[i]->tsdf < 0.0f) cube |= 1 << i;
      if (!usable) return false;
    }
    return true;
  }

  void addCube(int x, int y, int z) {
    const TsdfVoxel* c[8];
    int cube = 0;
    if (!corners(x, y, z, c, cube)) return;
    const int edges = pcl::edgeTable[cube];
    if (edges == 0) return;
    if (truncated_corners_ && jumpsThroughTruncation(c, edges)) return;
    std::uint32_t vid[12];
    for (int e = 0; e < 12; ++e)
      if (edges & (1 << e)) vid[e] = edgeVertex(x, y, z, e, c);
    const int* tri = pcl::triTable[cube];
    for (int i = 0; tri[i] != -1; i += 3) {
      // Bourke's triangles are clockwise seen from the positive side; the positive side
      // (free space) is where the cameras were, so the order is swapped.
      const std::array<std::uint32_t, 3> t{vid[tri[i]], vid[tri[i + 2]], vid[tri[i + 1]]};
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
      mesh_.triangles.push_back(t);
    }
  }

  /// The vertex on edge e of the cube at (x, y, z), made at the zero crossing when it is new.
  std::uint32_t edgeVertex(int x, int y, int z, int e, const TsdfVoxel* const* c) {
    const int a = kEdge[e][0], b = kEdge[e][1];
    const int lo = kCorner[a][0] + kCorner[a][1] + kCorner[a][2] <=
                           kCorner[b][0] + kCorner[b][1] + kCorner[b][2]
                       ? a
                       : b;
    const int axis = kCorner[a][0] != kCorner[b][0] ? 0 : (kCorner[a][1] != kCorner[b][1] ? 1 : 2);
    const std::int64_t gx0 = g0_[0], gy0 = g0_[1], gz0 = g0_[2];
    const std::uint64_t ek =
        edgeKey(gx0 + x + kCorner[lo][0], gy0 + y + kCorner[lo][1], gz0 + z + kCorner[lo][2], axis);
    bool inserted = false;
    const auto next = static_cast<std::uint32_t>(mesh_.vertices.points.size());
    const std::uint32_t id = edge_vertex_.findOrInsert(ek, next, inserted);
    if (!inserted) return id;
    const float fa = c[a]->tsdf, fb = c[b]->tsdf;
    const float t = fa / (fa - fb);  // signs differ, so fa - fb != 0
    const Eigen::Vector3f pa(static_cast<float>(gx0 + x + kCorner[a][0]),
                             static_cast<float>(gy0 + y + kCorner[a][1]),
                             static_cast<float>(gz0 + z + kCorner[a][2]));
    const Eigen::Vector3f pb(static_cast<float>(gx0 + x + kCorner[b][0]),
                             static_cast<float>(gy0 + y + kCorner[b][1]),
                             static_cast<float>(gz0 + z + kCorner[b][2]));
    mesh_.vertices.points.push_back((pa + t * (pb - pa)) * vs_);
    std::array<std::uint8_t, 3> rgb;
    for (int k = 0; k < 3; ++k)
      rgb[k] = static_cast<std::uint8_t>(c[a]->rgb[k] + t * (c[b]->rgb[k] - c[a]->rgb[k]) + 0.5f);
    mesh_.vertices.colors.push_back(rgb);
    return id;
  }

  const TsdfVolume& volume_;
  TriangleMesh mesh_;
  KeyIndexMap edge_vertex_;
  const float vs_, w_min_;
  const bool truncated_corners_;
  const TsdfBlock* nb_[8] = {};
  std::int64_t g0_[3] = {0, 0, 0};  // the block's first voxel in the global lattice
};

}  // namespace

TriangleMesh extractMesh(const TsdfVolume& volume, float min_weight, bool truncated_corners) {
  CubeMesher mesher(volume, min_weight, truncated_corners);
  for (const TsdfBlock* block : blocksInKeyOrder(volume)) mesher.addBlock(*block);
  TriangleMesh mesh = mesher.take();
  addVertexNormals(mesh);
  return mesh;
}

}  // namespace mapfuse::mapping::detail
