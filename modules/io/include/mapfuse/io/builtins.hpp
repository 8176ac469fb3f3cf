#pragma once
// Registers the io module's plugins: grabbers tum, seven_scenes, redwood, openni2 and exporters
// ply, pcd.
#include "mapfuse/core/registry.hpp"

namespace mapfuse::io {

void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::io
