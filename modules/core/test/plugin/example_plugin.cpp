// A tiny out-of-tree plugin: registers one type of a test-only interface.
#include "example_interface.hpp"
#include "mapfuse/core/plugin.hpp"

MAPFUSE_PLUGIN(registry) {
  registry.of<mapfuse::test::Greeter>().add<mapfuse::test::LoudGreeter>(
      "loud", "Greets in capitals (loaded from a plugin library).");
}
