#include "mapfuse/core/registry.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <filesystem>

#include "mapfuse/core/log.hpp"
#include "mapfuse/core/plugin.hpp"

namespace mapfuse {

PluginRegistry::PluginRegistry() = default;
// Libraries stay loaded for the life of the process: objects they created may outlive us.
PluginRegistry::~PluginRegistry() = default;

std::vector<TypeDescription> PluginRegistry::describeAll() const {
  std::vector<TypeDescription> out;
  for (const auto& kv : registries_) {
    auto d = kv.second->describe();
    out.insert(out.end(), d.begin(), d.end());
  }
  return out;
}

void PluginRegistry::loadLibrary(const std::string& path) {
  if (!std::filesystem::exists(path))
    throw ConfigError("plugin library '" + path + "' does not exist");
  // The same library again (a pipeline is parsed for the robots and again for the server's
  // fusion) is already registered: registering its types twice would be an error.
  std::error_code ec;
  const auto canonical = std::filesystem::canonical(path, ec);
  for (const auto& loaded : libraries_) {
    std::error_code ec2;
    if (!ec && std::filesystem::canonical(loaded, ec2) == canonical && !ec2) return;
  }
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr)
    throw ConfigError("cannot load plugin library '" + path + "': " + dlerror());
  using AbiFn = int (*)();
  using RegisterFn = void (*)(PluginRegistry*);
  auto abi = reinterpret_cast<AbiFn>(dlsym(handle, "mapfuse_plugin_abi_version"));
  auto reg = reinterpret_cast<RegisterFn>(dlsym(handle, "mapfuse_register_plugins"));
  if (reg == nullptr || abi == nullptr)
    throw ConfigError(
        "plugin library '" + path +
        "' exports no mapfuse_register_plugins(); define it with MAPFUSE_PLUGIN(...)");
  if (abi() != MAPFUSE_PLUGIN_ABI_VERSION)
    throw ConfigError("plugin library '" + path + "' was built for plugin ABI " +
                      std::to_string(abi()) + ", this mapfuse has ABI " +
                      std::to_string(MAPFUSE_PLUGIN_ABI_VERSION) + "; rebuild it");
  reg(this);
  libraries_.push_back(path);
  logger().debug("loaded plugin library {}", path);
}

}  // namespace mapfuse
