#include "mapfuse/fusion/builtins.hpp"

namespace mapfuse::fusion {

void registerBuiltins(PluginRegistry& registry) { (void)registry; }

}  // namespace mapfuse::fusion
