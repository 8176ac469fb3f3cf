#include "mapfuse/pipeline/builtins.hpp"

namespace mapfuse {

void registerBuiltins(PluginRegistry& /*registry*/) {}

}  // namespace mapfuse
