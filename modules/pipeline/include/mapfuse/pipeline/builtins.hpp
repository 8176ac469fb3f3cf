#pragma once
#include "mapfuse/core/registry.hpp"

namespace mapfuse {

/// Registers every built-in plugin of every module into `registry`.
void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse
