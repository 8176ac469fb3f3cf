#include "mapfuse/core/log.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>

#include "mapfuse/core/error.hpp"

namespace mapfuse {

spdlog::logger& logger() {
  // Function-local static: created on first use, thread-safe; it carries no parameters of any
  // pipeline, only where messages go.
  static std::shared_ptr<spdlog::logger> instance = [] {
    auto l = spdlog::stderr_color_mt("mapfuse");
    l->set_pattern("[%^%l%$] %v");
    l->set_level(spdlog::level::info);
    return l;
  }();
  return *instance;
}

void setLogLevel(const std::string& level) {
  const auto lvl = spdlog::level::from_str(level);
  if (lvl == spdlog::level::off && level != "off")
    throw ConfigError("unknown log level '" + level +
                      "'; valid: trace, debug, info, warn, error, off");
  logger().set_level(lvl);
}

}  // namespace mapfuse
