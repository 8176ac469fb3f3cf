// mapfuse: the command-line program. Thin: parses arguments and calls the modules (DESIGN §2).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>

#include "cli.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/pipeline/builtins.hpp"

int main(int argc, char** argv) {
  using namespace mapfuse;
  cli::Context ctx;
  CLI::App app{"mapfuse: fuse the RGB-D maps of several robots into one coloured map", "mapfuse"};
  app.set_version_flag("--version", std::string("mapfuse ") + MAPFUSE_VERSION);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->capture_default_str();
  app.require_subcommand(1);
  app.parse_complete_callback([&] { setLogLevel(log_level); });

#define MAPFUSE_COMMAND(name) cli::add_##name##_command(app, ctx);
#include "commands.inc"
#undef MAPFUSE_COMMAND

  try {
    registerBuiltins(ctx.registry);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const Error& e) {
    std::cerr << "mapfuse: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "mapfuse: internal error: " << e.what() << "\n";
    return 2;
  }
  // Output that never reached stdout (a full disk, /dev/full, a closed pipe) is a failure too.
  std::cout.flush();
  if (std::fflush(stdout) != 0 || std::ferror(stdout) || !std::cout) {
    std::cerr << "mapfuse: error: cannot write to standard output: " << std::strerror(errno)
              << "\n";
    return 1;
  }
  return ctx.exit_code;
}
