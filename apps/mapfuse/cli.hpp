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

/// The exit codes of `mapfuse` (docs/cli.md has the table users read).
constexpr int kExitOk = 0;
constexpr int kExitError = 1;             ///< input data, a file, a device or the network
constexpr int kExitInternalError = 2;     ///< a bug: please report it with the message
constexpr int kExitUnusable = 3;          ///< `optimize`: the result is not usable, nothing written
constexpr int kExitNoDisplay = 4;         ///< rendering needs X: no $DISPLAY and no Xvfb
constexpr int kExitBadConfiguration = 5;  ///< the command line, a pipeline or a parameter

/// `--json [FILE]`, the same in every command: without FILE the JSON goes to stdout instead of
/// the table; with FILE the table goes to stdout and the JSON to FILE (atomically); FILE "-" is
/// stdout.
struct JsonOption {
  std::string path;  ///< "" none, "-" stdout, else a file
  CLI::Option* option = nullptr;
  void add(CLI::App& cmd, const std::string& what = "the result");
  /// After parsing: "-" when --json was given without FILE.
  const std::string& target();
};

void warnDeprecated(const std::string& old_name, const std::string& new_name);

/// An old spelling of an option, hidden from --help: it sets `current` and warns once that
/// `old_name` is deprecated.
template <class T>
void addDeprecatedAlias(CLI::App& cmd, const std::string& old_name, const std::string& new_name,
                        T& target) {
  cmd.add_option_function<T>(
         old_name,
         [&target, old_name, new_name](const T& v) {
           target = v;
           warnDeprecated(old_name, new_name);
         },
         "deprecated: use " + new_name)
      ->group("");
}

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
