#include "mapfuse/pipeline/builtins.hpp"

#include "mapfuse/io/builtins.hpp"
#include "mapfuse/mapping/builtins.hpp"
#if MAPFUSE_HAVE_REGISTRATION
#include "mapfuse/registration/builtins.hpp"
#endif
#if MAPFUSE_HAVE_GRAPH
#include "mapfuse/graph/builtins.hpp"
#endif

namespace mapfuse {

void registerBuiltins(PluginRegistry& registry) {
  io::registerBuiltins(registry);
  mapping::registerBuiltins(registry);
#if MAPFUSE_HAVE_REGISTRATION
  registration::registerBuiltins(registry);
#endif
#if MAPFUSE_HAVE_GRAPH
  graph::registerBuiltins(registry);
#endif
}

}  // namespace mapfuse
