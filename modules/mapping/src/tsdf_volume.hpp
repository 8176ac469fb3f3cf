#pragma once
// The hashed TSDF volume shared by integration (tsdf_mapper.cpp) and marching cubes
// (tsdf_mesh.cpp). Voxel (i, j, k) of the whole volume samples the distance field at the lattice
// point (i, j, k) * voxel_size; block (bx, by, bz) holds voxels 8*b .. 8*b + 7 on each axis.
#include <array>
#include <cstdint>
#include <deque>

#include "key_index_map.hpp"
#include "mapfuse/mapping/map_geometry.hpp"

namespace mapfuse::mapping::detail {

constexpr int kBlockSide = 8;
constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;
/// Block coordinates are packed 21 bits per axis; voxel coordinates must also fit 20 bits per
/// axis for the mesh's edge keys, so blocks are limited to ±2^16 (±5 km at 1 cm).
constexpr std::int64_t kMaxBlockCoord = std::int64_t{1} << 16;

struct TsdfVoxel {
  float tsdf = 1.0f;    ///< signed distance / truncation, in [-1, 1]; + in front of the surface
  float weight = 0.0f;  ///< 0: never observed
  std::array<std::uint8_t, 3> rgb{0, 0, 0};
};

struct TsdfBlock {
  std::int32_t bx = 0, by = 0, bz = 0;
  std::uint32_t stamp = 0;  ///< last frame that listed this block (de-duplication)
  std::array<TsdfVoxel, kBlockVoxels> voxels;
};

inline int voxelIndex(int x, int y, int z) {
  return (z * kBlockSide + y) * kBlockSide + x;
}

inline std::uint64_t packBlockKey(std::int64_t x, std::int64_t y, std::int64_t z) {
  constexpr std::int64_t off = std::int64_t{1} << 20;
  return (static_cast<std::uint64_t>(x + off) << 42) | (static_cast<std::uint64_t>(y + off) << 21) |
         static_cast<std::uint64_t>(z + off);
}

struct TsdfVolume {
  double voxel_size_m = 0.01;
  double truncation_m = 0.04;
  std::deque<TsdfBlock> blocks;  ///< a deque: growing never moves a block
  KeyIndexMap index;             ///< packed block key -> position in `blocks`

  const TsdfBlock* find(std::int64_t bx, std::int64_t by, std::int64_t bz) const {
    const std::uint32_t i = index.find(packBlockKey(bx, by, bz));
    return i == KeyIndexMap::kNone ? nullptr : &blocks[i];
  }
};

/// Marching cubes over every block (in block-key order, so the output does not depend on the
/// integration order): one vertex per crossed edge shared by its cubes, colours interpolated,
/// cubes with a corner below `min_weight` or at the truncation limit skipped.
/// Marching cubes; `truncated_corners` also meshes cubes with a corner at the truncation limit
/// unless a crossed edge jumps from one limit to the other (TsdfMapperParams).
TriangleMesh extractMesh(const TsdfVolume& volume, float min_weight, bool truncated_corners);

}  // namespace mapfuse::mapping::detail
