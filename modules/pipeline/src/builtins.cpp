#include "mapfuse/pipeline/builtins.hpp"

#include "mapfuse/codec/builtins.hpp"
#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/mapping/builtins.hpp"
#include "mapfuse/registration/builtins.hpp"
#if MAPFUSE_HAVE_DETECTION
#include "mapfuse/detection/builtins.hpp"
#endif
#if MAPFUSE_HAVE_FUSION
#include "mapfuse/fusion/builtins.hpp"
#endif

namespace mapfuse {

void registerBuiltins(PluginRegistry& registry) {
  io::registerBuiltins(registry);
  codec::registerBuiltins(registry);
  mapping::registerBuiltins(registry);
  registration::registerBuiltins(registry);
  graph::registerBuiltins(registry);
#if MAPFUSE_HAVE_DETECTION
  detection::registerBuiltins(registry);
#endif
#if MAPFUSE_HAVE_FUSION
  fusion::registerBuiltins(registry);
#endif
}

}  // namespace mapfuse
