#pragma once
#include "mapfuse/core/registry.hpp"

namespace mapfuse::codec {

/// Registers the built-in depth codecs (palette_rans8, png) and colour codecs (jpeg, png).
void registerBuiltins(PluginRegistry& registry);

}  // namespace mapfuse::codec
