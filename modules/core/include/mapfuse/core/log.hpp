#pragma once
// Logging through spdlog. One named logger "mapfuse" to stderr; the CLI sets its level.
#include <spdlog/spdlog.h>

namespace mapfuse {

/// The project's logger (stderr, "[level] message").
spdlog::logger& logger();
/// "trace", "debug", "info", "warn", "error", "off"; throws ConfigError on another name.
void setLogLevel(const std::string& level);

}  // namespace mapfuse
