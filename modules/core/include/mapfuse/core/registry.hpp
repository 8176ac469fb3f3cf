#pragma once
// Plugin registry (DESIGN §3). One Registry per stage interface maps a type name to a factory and
// its parameter descriptions. There is no global registry: the program owns a PluginRegistry,
// each module registers its built-ins explicitly (mapfuse::<module>::registerBuiltins) and
// out-of-tree plugins register theirs from a shared library (see plugin.hpp).
//
// An interface I declares `static constexpr const char* kInterfaceName = "grabber";`.
// An implementation Impl declares `using Params = ...;` and a constructor `explicit Impl(Params)`.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/params.hpp"

namespace mapfuse {

struct TypeDescription {
  std::string interface_name;
  std::string type;
  std::string summary;
  std::vector<ParamInfo> params;
};

class RegistryBase {
 public:
  virtual ~RegistryBase() = default;
  virtual std::vector<TypeDescription> describe() const = 0;
};

template <class Interface>
class Registry final : public RegistryBase {
 public:
  using Factory =
      std::function<std::unique_ptr<Interface>(const Config&, const YAML::Node& params)>;

  /// Registers Impl under `type`. Registering a name twice is a programmer error (ConfigError).
  template <class Impl>
  void add(const std::string& type, const std::string& summary) {
    addFactory(
        type, summary, describeParams<typename Impl::Params>(),
        [type](const Config& cfg, const YAML::Node& params) -> std::unique_ptr<Interface> {
          const std::string owner = std::string(Interface::kInterfaceName) + " '" + type + "'";
          return std::make_unique<Impl>(parseParams<typename Impl::Params>(cfg, params, owner));
        });
  }

  void addFactory(const std::string& type, const std::string& summary,
                  std::vector<ParamInfo> params, Factory factory) {
    if (entries_.count(type))
      throw ConfigError(std::string(Interface::kInterfaceName) + " type '" + type +
                        "' is registered twice");
    entries_[type] = Entry{summary, std::move(params), std::move(factory)};
  }

  bool has(const std::string& type) const { return entries_.count(type) != 0; }
  std::vector<std::string> types() const {
    std::vector<std::string> out;
    for (const auto& kv : entries_) out.push_back(kv.first);
    return out;
  }

  /// Creates the stage a YAML node describes; unknown types list the valid ones.
  std::unique_ptr<Interface> create(const Config& cfg, const StageSpec& spec) const {
    auto it = entries_.find(spec.type);
    if (it == entries_.end()) {
      const YAML::Node at = spec.node.IsMap() && spec.node["type"] ? spec.node["type"] : spec.node;
      throw ConfigError(cfg.where(at) + ": unknown " + Interface::kInterfaceName + " type '" +
                        spec.type + "'" + suggestion(spec.type, types()) +
                        "; valid types: " + joinNames(types()));
    }
    return it->second.factory(cfg, spec.params);
  }
  /// Creates a stage with default parameters (tests, benchmarks).
  std::unique_ptr<Interface> create(const std::string& type) const {
    Config empty = Config::fromString("{}", "<defaults>");
    StageSpec spec{type, YAML::Node(), YAML::Node()};
    return create(empty, spec);
  }

  std::vector<TypeDescription> describe() const override {
    std::vector<TypeDescription> out;
    for (const auto& [type, e] : entries_)
      out.push_back({Interface::kInterfaceName, type, e.summary, e.params});
    return out;
  }

 private:
  struct Entry {
    std::string summary;
    std::vector<ParamInfo> params;
    Factory factory;
  };
  std::map<std::string, Entry> entries_;
};

class PluginRegistry {
 public:
  PluginRegistry();
  ~PluginRegistry();
  PluginRegistry(const PluginRegistry&) = delete;
  PluginRegistry& operator=(const PluginRegistry&) = delete;

  /// The registry of one interface, created on first use.
  template <class Interface>
  Registry<Interface>& of() {
    auto& slot = registries_[Interface::kInterfaceName];
    if (!slot) slot = std::make_unique<Registry<Interface>>();
    return static_cast<Registry<Interface>&>(*slot);
  }
  template <class Interface>
  const Registry<Interface>& of() const {
    return const_cast<PluginRegistry*>(this)->of<Interface>();
  }

  /// Every registered type of every interface, sorted by interface then type.
  std::vector<TypeDescription> describeAll() const;

  /// Loads an out-of-tree plugin library and calls its mapfuse_register_plugins().
  /// Throws ConfigError when the file is missing, not a library, or exports no entry point.
  /// Loading a library that is loaded already (the same file by any path) does nothing.
  void loadLibrary(const std::string& path);
  const std::vector<std::string>& loadedLibraries() const { return libraries_; }

 private:
  std::map<std::string, std::unique_ptr<RegistryBase>> registries_;
  std::vector<std::string> libraries_;
};

}  // namespace mapfuse
