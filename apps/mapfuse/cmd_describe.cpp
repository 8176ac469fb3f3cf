// `mapfuse describe [TYPE]`: every registered stage type with its parameters.
#include <iostream>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"

namespace mapfuse::cli {

void add_describe_command(CLI::App& app, Context& ctx) {
  auto* cmd =
      app.add_subcommand("describe", "List stage types, their parameters, defaults and docs");
  auto type = std::make_shared<std::string>();
  auto plugins = std::make_shared<std::vector<std::string>>();
  cmd->add_option("type", *type, "Only this type (e.g. voxel)");
  cmd->add_option("--plugin", *plugins, "Load an out-of-tree plugin library first");
  cmd->callback([&ctx, type, plugins] {
    for (const auto& p : *plugins) ctx.registry.loadLibrary(p);
    bool found = false;
    std::string current;
    for (const auto& d : ctx.registry.describeAll()) {
      if (!type->empty() && d.type != *type) continue;
      found = true;
      if (d.interface_name != current) {
        current = d.interface_name;
        std::cout << "\n" << current << ":\n";
      }
      std::cout << "  " << d.type << " - " << d.summary << "\n";
      for (const auto& p : d.params) {
        std::cout << "      " << p.name << " (" << p.type;
        if (!p.unit.empty()) std::cout << ", " << p.unit;
        std::cout << ") = " << p.default_value;
        if (!p.choices.empty()) std::cout << "  [" << joinNames(p.choices) << "]";
        std::cout << "\n          " << p.doc << "\n";
      }
    }
    if (!type->empty() && !found) throw ConfigError("no stage type named '" + *type + "'");
  });
}

}  // namespace mapfuse::cli
