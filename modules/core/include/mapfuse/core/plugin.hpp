#pragma once
// What an out-of-tree plugin library exports. Build a shared library that links the mapfuse
// modules whose interfaces it implements and define, once:
//
//   MAPFUSE_PLUGIN(registry) {
//     registry.of<mapfuse::Mapper>().add<MyMapper>("my_mapper", "What it does.");
//   }
//
// then name the library in a pipeline: `plugins: [path/to/libmy_plugin.so]`.
#include "mapfuse/core/registry.hpp"

/// Bumped whenever the registry or a stage interface changes incompatibly.
#define MAPFUSE_PLUGIN_ABI_VERSION 1

#define MAPFUSE_PLUGIN(registry_var)                                               \
  extern "C" int mapfuse_plugin_abi_version() {                                    \
    return MAPFUSE_PLUGIN_ABI_VERSION;                                             \
  }                                                                                \
  static void mapfuse_plugin_register_impl(mapfuse::PluginRegistry& registry_var); \
  extern "C" void mapfuse_register_plugins(mapfuse::PluginRegistry* r) {           \
    mapfuse_plugin_register_impl(*r);                                              \
  }                                                                                \
  static void mapfuse_plugin_register_impl(mapfuse::PluginRegistry& registry_var)
