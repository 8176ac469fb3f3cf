#pragma once
// Registers the mapping module's plugins (mappers "voxel", "tsdf" and, when OctoMap was found,
// "octomap").
#include "mapfuse/core/registry.hpp"

namespace mapfuse::mapping {

void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::mapping
