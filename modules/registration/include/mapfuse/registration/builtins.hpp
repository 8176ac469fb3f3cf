#pragma once
#include "mapfuse/core/registry.hpp"

namespace mapfuse::registration {

/// Registers keypoint_registration {orb, sift, akaze} and refiner {gicp, icp, fast_gicp}.
void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::registration
