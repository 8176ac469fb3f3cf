#pragma once
// Registers the mapping module's plugins (mapper "voxel").
#include "mapfuse/core/registry.hpp"

namespace mapfuse::mapping {

void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::mapping
