#pragma once
// The fusion module's built-in plugins, registered explicitly (DESIGN §3).
#include "mapfuse/core/registry.hpp"

namespace mapfuse::fusion {

void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::fusion
