#pragma once
// The sim module's plugins. The simulator is a command (`mapfuse simulate`) writing TUM folders
// that the `tum` grabber reads; it registers no stage types yet.
#include "mapfuse/core/registry.hpp"

namespace mapfuse::sim {

void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::sim
