#include "mapfuse/mapping/builtins.hpp"

#include "mapfuse/mapping/voxel_mapper.hpp"

namespace mapfuse::mapping {

void registerBuiltins(PluginRegistry& registry) {
  registry.of<Mapper>().add<VoxelMapper>(
      "voxel",
      "Fuses depth + colour at given poses into a sparse voxel grid (centroid, mean colour).");
}

}  // namespace mapfuse::mapping
