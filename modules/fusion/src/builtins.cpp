#include "mapfuse/fusion/builtins.hpp"

#include "mapfuse/fusion/link_node_fuser.hpp"

namespace mapfuse::fusion {

void registerBuiltins(PluginRegistry& registry) {
  registry.of<Fuser>().add<LinkNodeFuser>(
      "link_node",
      "Paper eq. 5 alignment through link-nodes, PCM + cycle rejection of bad links, joint "
      "optimization");
}

}  // namespace mapfuse::fusion
