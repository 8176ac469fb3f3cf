#pragma once
// The map viewer's HTTP server (cpp-httplib): one page (resources/web) that draws an output
// folder with three.js served from its installed files, and read-only JSON/binary endpoints.
// docs/viewer.md lists the endpoints and the security rules:
// - binds 127.0.0.1 unless told otherwise; any other address needs allow_remote and a token;
// - only GET and HEAD; nothing outside the served folder, the page's folder and three.js's folder;
// - with a token, every request must carry it (?token=, "Authorization: Bearer", or the cookie
//   the page gets on its first authorised load).
#include <cstddef>
#include <memory>
#include <string>

namespace mapfuse::web {

struct ViewerOptions {
  std::string folder;                  ///< the output folder to show
  std::string host = "127.0.0.1";      ///< address to bind
  int port = 8080;                     ///< 0 picks a free port
  bool allow_remote = false;           ///< required to bind a non-loopback address
  std::string token;                   ///< required with a non-loopback address; "" = none
  std::string page_dir;                ///< "": webResourceDir()
  std::string three_dir;               ///< "": threeJsDir()
  std::size_t point_budget = 1000000;  ///< most points /api/map sends
  /// The live folder inside `folder` shown while it is newer (output_folder.hpp); "" = never.
  std::string live_folder = "live";
  double max_wait_s = 25;  ///< longest a /api/version?after= request is held open

  /// What is wrong, in words ("" when valid).
  std::string validate() const;
};

/// "HOST:PORT" (or "[::1]:PORT") into host and port; throws ConfigError naming the value.
void parseHostPort(const std::string& value, std::string& host, int& port);

/// resources/web: MAPFUSE_RESOURCE_DIR/web, the source tree's, or the installed one.
std::string webResourceDir();
/// Debian libjs-three's folder (MAPFUSE_THREE_DIR overrides it).
std::string threeJsDir();

class ViewerServer {
 public:
  /// Binds (throws ConfigError / IoError naming the address) and serves on a thread.
  explicit ViewerServer(ViewerOptions options);
  ~ViewerServer();  ///< stops
  ViewerServer(const ViewerServer&) = delete;
  ViewerServer& operator=(const ViewerServer&) = delete;

  int port() const;
  /// The page's URL (with ?token= when there is one).
  std::string url() const;
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mapfuse::web
