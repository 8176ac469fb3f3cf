#pragma once
// The detection module's built-in plugins, registered explicitly (DESIGN §3).
#include "mapfuse/core/registry.hpp"

namespace mapfuse::detection {

void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::detection
