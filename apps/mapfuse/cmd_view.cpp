// `mapfuse view DIR [--http ADDR:PORT] [--http-allow-remote --http-token-file F]`: serves a
// finished output folder (`mapfuse run --out DIR`) to a browser (docs/viewer.md). Also the
// pieces `mapfuse run --view` and `mapfuse serve --http` share.
#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <thread>

#include "cli.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/web/access.hpp"
#include "mapfuse/web/viewer_server.hpp"
#include "view_flags.hpp"

namespace mapfuse::cli {
namespace {

std::atomic<bool> g_view_stop{false};  // set by SIGINT / SIGTERM only
extern "C" void onViewStopSignal(int) {
  g_view_stop = true;
}

/// The token: the first line of the file, without surrounding whitespace.
std::string readToken(const std::string& path) {
  std::string t = readFile(path);
  t = t.substr(0, t.find('\n'));
  while (!t.empty() && (t.back() == '\r' || t.back() == ' ' || t.back() == '\t')) t.pop_back();
  if (t.empty()) throw ConfigError("--http-token-file " + path + ": the file is empty");
  return t;
}

}  // namespace

void addHttpViewOptions(CLI::App* cmd, HttpViewArgs& a) {
  cmd->add_flag("--http-allow-remote", a.allow_remote,
                "Allow a non-loopback --http address (then a token is required)");
  cmd->add_option("--http-token-file", a.token_file,
                  "File whose first line is the token every request must carry (?token=)");
  cmd->add_option("--point-budget", a.point_budget, "Most map points sent to the browser")
      ->capture_default_str();
}

std::unique_ptr<web::ViewerServer> startViewer(const std::string& folder, const HttpViewArgs& a) {
  web::ViewerOptions o;
  o.folder = folder;
  web::parseHostPort(a.http, o.host, o.port);
  o.allow_remote = a.allow_remote;
  if (!a.token_file.empty()) o.token = readToken(a.token_file);
  o.point_budget = a.point_budget;
  auto server = std::make_unique<web::ViewerServer>(o);
  std::cout << "viewer: " << server->url() << std::endl;
  return server;
}

void serveUntilStopped(web::ViewerServer& server, const std::string& folder) {
  std::cout << "serving " << folder << " until Ctrl-C" << std::endl;
  std::signal(SIGINT, onViewStopSignal);
  std::signal(SIGTERM, onViewStopSignal);
  while (!g_view_stop) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  server.stop();
}

void serveFolderUntilStopped(const std::string& folder, const HttpViewArgs& a) {
  auto server = startViewer(folder, a);
  serveUntilStopped(*server, folder);
}

void add_view_command(CLI::App& app, Context&) {
  struct Args {
    std::string folder;
    HttpViewArgs http;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("view", "Show an output folder in a browser (HTTP viewer)");
  cmd->add_option("folder", a->folder, "Output folder of `mapfuse run --out`")->required();
  cmd->add_option("--http", a->http.http, "Address to serve on (ADDR:PORT; port 0 picks one)")
      ->capture_default_str();
  addHttpViewOptions(cmd, a->http);
  cmd->callback([a] { serveFolderUntilStopped(a->folder, a->http); });
}

}  // namespace mapfuse::cli
