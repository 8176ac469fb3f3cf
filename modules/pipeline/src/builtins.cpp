#include "mapfuse/pipeline/builtins.hpp"

#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/mapping/builtins.hpp"
#include "mapfuse/registration/builtins.hpp"

namespace mapfuse {

void registerBuiltins(PluginRegistry& registry) {
  io::registerBuiltins(registry);
  mapping::registerBuiltins(registry);
  registration::registerBuiltins(registry);
  graph::registerBuiltins(registry);
}

}  // namespace mapfuse
