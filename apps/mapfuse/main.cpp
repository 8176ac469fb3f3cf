// mapfuse: the command-line program. Thin: parses arguments and calls the modules (DESIGN §2).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <memory>

#include "cli.hpp"
#include "crash_report.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/pipeline/builtins.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "mapfuse/render/virtual_display.hpp"

int main(int argc, char** argv) {
  using namespace mapfuse;
  cli::installCrashReport();
  cli::Context ctx;
  CLI::App app{"mapfuse: fuse the RGB-D maps of several robots into one coloured map", "mapfuse"};
  app.set_version_flag("--version", std::string("mapfuse ") + MAPFUSE_VERSION);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str();
  app.require_subcommand(1);
  // One convention for every sub-command (docs/cli.md): global options such as --log-level are
  // accepted after the sub-command too, and --help shows every default.
  app.fallthrough();
  app.option_defaults()->always_capture_default();
  // Commands that may render (snapshots, the simulator) get a private Xvfb when this process has
  // no display, started here before any thread runs and stopped when main() returns.
  std::unique_ptr<render::VirtualDisplay> virtual_display;
  app.parse_complete_callback([&] {
    setLogLevel(log_level);
    bool renders = false;
    for (const char* name : {"run", "render", "simulate", "serve", "agent"})
      renders = renders || app.got_subcommand(name);
    if (app.got_subcommand("eval")) renders = app.get_subcommand("eval")->got_subcommand("map");
    if (renders) virtual_display = render::VirtualDisplay::startIfNeeded();
  });

#define MAPFUSE_COMMAND(name) cli::add_##name##_command(app, ctx);
#include "commands.inc"
#undef MAPFUSE_COMMAND
  cli::nameOutputTypes(app);

  try {
    registerBuiltins(ctx.registry);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints help, the version or the problem
    return code == 0 ? 0 : cli::kExitBadConfiguration;
  } catch (const render::NoDisplayError& e) {
    std::cerr << "mapfuse: error: " << e.what() << "\n";
    return cli::kExitNoDisplay;
  } catch (const ConfigError& e) {
    std::cerr << "mapfuse: error: " << e.what() << "\n";
    return cli::kExitBadConfiguration;
  } catch (const Error& e) {
    std::cerr << "mapfuse: error: " << e.what() << "\n";
    return cli::kExitError;
  } catch (const std::exception& e) {
    std::cerr << "mapfuse: internal error: " << e.what() << "\n";
    return cli::kExitInternalError;
  }
  // Output that never reached stdout (a full disk, /dev/full, a closed pipe) is a failure too.
  std::cout.flush();
  if (std::fflush(stdout) != 0 || std::ferror(stdout) || !std::cout) {
    std::cerr << "mapfuse: error: cannot write to standard output: " << std::strerror(errno)
              << "\n";
    return cli::kExitError;
  }
  return ctx.exit_code;
}
