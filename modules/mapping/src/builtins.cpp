#include "mapfuse/mapping/builtins.hpp"

#include "mapfuse/mapping/tsdf_mapper.hpp"
#include "mapfuse/mapping/voxel_mapper.hpp"
#if defined(MAPFUSE_HAVE_OCTOMAP)
#include "mapfuse/mapping/octomap_mapper.hpp"
#endif

namespace mapfuse::mapping {

void registerBuiltins(PluginRegistry& registry) {
  auto& mappers = registry.of<Mapper>();
  mappers.add<VoxelMapper>(
      "voxel",
      "Fuses depth + colour at given poses into a sparse voxel grid (centroid, mean colour).");
  mappers.add<TsdfMapper>(
      "tsdf",
      "Truncated signed distance volume (hashed 8^3 blocks, colour per voxel); marching-cubes "
      "mesh, exported as PLY.");
#if defined(MAPFUSE_HAVE_OCTOMAP)
  mappers.add<OctomapMapper>(
      "octomap",
      "OctoMap ColorOcTree by ray casting from each camera (free and occupied space); .ot/.bt.");
#endif
}

}  // namespace mapfuse::mapping
