#include "mapfuse/sim/builtins.hpp"

namespace mapfuse::sim {

void registerBuiltins(PluginRegistry& /*registry*/) {}

}  // namespace mapfuse::sim
