#pragma once
#include "mapfuse/core/registry.hpp"

namespace mapfuse::graph {

/// Registers the graph module's built-in stages: optimizers `ceres`, `pcl_lum`, `pcl_elch`.
void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::graph
