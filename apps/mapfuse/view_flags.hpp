#pragma once
// The viewer's command-line options, shared by `mapfuse view`, `mapfuse run --view` and
// `mapfuse serve --http` (docs/viewer.md).
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

namespace mapfuse::web {
class ViewerServer;
}

namespace mapfuse::cli {

struct HttpViewArgs {
  std::string http = "127.0.0.1:8080";  ///< ADDR:PORT
  bool allow_remote = false;
  std::string token_file;
  std::size_t point_budget = 1000000;
};

/// --http-allow-remote, --http-token-file, --point-budget (the --http option itself is added by
/// each command, with its own wording).
void addHttpViewOptions(CLI::App* cmd, HttpViewArgs& args);

/// A viewer server on `folder` (throws ConfigError for a bad address or a missing token); prints
/// its URL.
std::unique_ptr<web::ViewerServer> startViewer(const std::string& folder, const HttpViewArgs& args);

/// startViewer, then serves until SIGINT or SIGTERM.
void serveFolderUntilStopped(const std::string& folder, const HttpViewArgs& args);

/// Serves with `server` until SIGINT or SIGTERM, then stops it.
void serveUntilStopped(web::ViewerServer& server, const std::string& folder);

}  // namespace mapfuse::cli
