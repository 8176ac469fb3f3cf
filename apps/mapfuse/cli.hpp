#pragma once
// Shared by the sub-commands of `mapfuse`. Each cmd_<name>.cpp defines
//   void mapfuse::cli::add_<name>_command(CLI::App& app, Context& ctx);
// which adds a sub-command and its callback. Callbacks throw mapfuse::Error (or CLI11 errors);
// main() turns them into one clear message and a non-zero exit code.
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "mapfuse/core/format.hpp"  // strf, fixed: the commands' tables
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
  std::string target() const;
  /// True when the JSON replaces the table on stdout (progress and notes stay quiet then).
  bool toStdout() const { return target() == "-"; }
  /// Prints `table` unless the JSON goes to stdout, and writes `json_text` where --json says.
  void emit(const std::string& json_text, const std::string& table) const;
};

/// The one frame-range spelling (docs/cli.md): `--first N` (the first frame number) and
/// `--frames K` (how many frames from there; 0: to the end). A command that used to take
/// `--last M` keeps it hidden: it warns and means frames N..M.
struct FrameRangeOption {
  int first = 0;
  int frames = 0;  ///< 0: to the last frame
  /// Adds --first and --frames (and the hidden --last when `old_last`).
  void add(CLI::App& cmd, bool old_last = false);
  /// The same with other words: `prefix` names the options (`--<prefix>first`,
  /// `--<prefix>frames`, `--<prefix>last`), the docs say what they count.
  void add(CLI::App& cmd, bool old_last, const std::string& prefix, const std::string& first_doc,
           const std::string& frames_doc);
  /// The last frame number of the range when every `stride`-th frame is taken, or -1 for "to
  /// the end" (the grabbers' FrameRange::last). Throws ConfigError for a range that is empty.
  int last(int stride = 1) const;

 private:
  std::string prefix_;
  int old_last_ = -1;
  bool has_old_last_ = false;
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

/// The output convention in --help (docs/cli.md): every `--out` of every (sub-)command shows as
/// `--out DIR` (a folder the command writes into), every `--output` as `--output FILE` (the one
/// file it writes).
void nameOutputTypes(CLI::App& app);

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
