#include "mapfuse/detection/builtins.hpp"

namespace mapfuse::detection {

void registerBuiltins(PluginRegistry& registry) { (void)registry; }

}  // namespace mapfuse::detection
