#pragma once
// Shared by the sub-commands of `mapfuse`. Each cmd_<name>.cpp defines
//   void mapfuse::cli::add_<name>_command(CLI::App& app, Context& ctx);
// which adds a sub-command and its callback. Callbacks throw mapfuse::Error (or CLI11 errors);
// main() turns them into one clear message and a non-zero exit code.
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "mapfuse/core/registry.hpp"

namespace mapfuse::cli {

struct Context {
  /// Every built-in plugin, registered once at start-up.
  PluginRegistry registry;
  /// Exit code a command wants main() to return (0 unless it sets it).
  int exit_code = 0;
};

/// Writes `text` to `path` atomically, or to stdout when path is "-" or empty.
void writeOutput(const std::string& path, const std::string& text);

#define MAPFUSE_COMMAND(name) void add_##name##_command(CLI::App& app, Context& ctx);
#include "commands.inc"
#undef MAPFUSE_COMMAND

}  // namespace mapfuse::cli

namespace mapfuse::cli {
#define MAPFUSE_BENCH(name) void add_bench_##name(CLI::App& bench, Context& ctx);
#include "benches.inc"
#undef MAPFUSE_BENCH
}  // namespace mapfuse::cli

namespace mapfuse::cli {
/// `mapfuse eval <name>` beyond ate/rpe: eval_<name>.cpp defines add_eval_<name>(eval, ctx).
#define MAPFUSE_EVAL(name) void add_eval_##name(CLI::App& eval, Context& ctx);
#include "evals.inc"
#undef MAPFUSE_EVAL
}  // namespace mapfuse::cli
