#include "mapfuse/web/viewer_server.hpp"

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <httplib.h>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/web/access.hpp"
#include "mapfuse/web/output_folder.hpp"

namespace mapfuse::web {
namespace fs = std::filesystem;

std::string ViewerOptions::validate() const {
  if (folder.empty()) return "no folder to serve";
  if (port < 0 || port > 65535) return "port " + std::to_string(port) + " is not 0..65535";
  if (point_budget < 1) return "point budget must be >= 1";
  if (live_folder.find('/') != std::string::npos || live_folder == "." || live_folder == "..")
    return "live folder '" + live_folder + "' must be a plain name inside the folder";
  if (!(max_wait_s >= 0)) return "max_wait_s must be >= 0";
  if (!isLoopbackHost(host)) {
    if (!allow_remote)
      return "binding " + host +
             " makes the map readable from other machines: say so with --http-allow-remote "
             "(and give a token with --http-token-file)";
    if (token.size() < 16) return "a non-loopback address needs a token of at least 16 characters";
  }
  return "";
}

void parseHostPort(const std::string& value, std::string& host, int& port) {
  const std::size_t colon = value.rfind(':');
  if (colon == std::string::npos || colon + 1 == value.size())
    throw ConfigError("'" + value + "': expected ADDR:PORT, e.g. 127.0.0.1:8080");
  host = value.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  if (host.empty()) throw ConfigError("'" + value + "': no address before the port");
  const std::string p = value.substr(colon + 1);
  char* end = nullptr;
  const long n = std::strtol(p.c_str(), &end, 10);
  if (*end != '\0' || n < 0 || n > 65535)
    throw ConfigError("'" + value + "': port '" + p + "' is not a number 0..65535");
  port = static_cast<int>(n);
}

std::string webResourceDir() {
  if (const char* env = std::getenv("MAPFUSE_RESOURCE_DIR"); env && *env)
    return (fs::path(env) / "web").string();
#ifdef MAPFUSE_WEB_SOURCE_RESOURCES
  if (fs::exists(MAPFUSE_WEB_SOURCE_RESOURCES)) return MAPFUSE_WEB_SOURCE_RESOURCES;
#endif
#ifdef MAPFUSE_WEB_INSTALL_RESOURCES
  return MAPFUSE_WEB_INSTALL_RESOURCES;
#else
  return "resources/web";
#endif
}

std::string threeJsDir() {
  if (const char* env = std::getenv("MAPFUSE_THREE_DIR"); env && *env) return env;
  return "/usr/share/javascript/three";  // Debian libjs-three
}

namespace {

// cpp-httplib compresses "text/*", "application/javascript" and "application/json" bodies
// exactly so named, with Brotli at its highest quality when the browser accepts it: about 1 MB/s,
// 15 s for three.js and the map's JSON on a busy 2-core machine, for nothing on loopback. The
// big bodies are named with a charset, which it leaves alone; the page itself is small.
const char* const kJson = "application/json; charset=utf-8";

std::string mimeOf(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js") return "application/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".png") return "image/png";
  if (ext == ".json") return kJson;
  return "application/octet-stream";
}

/// "host" of a Host header value "host:port" / "[::1]:port".
std::string hostOf(const std::string& header) {
  if (!header.empty() && header.front() == '[') {
    const auto close = header.find(']');
    return close == std::string::npos ? header : header.substr(1, close - 1);
  }
  return header.substr(0, header.find(':'));
}

std::string cookieToken(const httplib::Request& req) {
  const std::string cookies = req.get_header_value("Cookie");
  const std::string key = "mapfuse_token=";
  for (std::size_t pos = 0; pos < cookies.size();) {
    while (pos < cookies.size() && (cookies[pos] == ' ' || cookies[pos] == ';')) ++pos;
    const std::size_t end = std::min(cookies.find(';', pos), cookies.size());
    if (cookies.compare(pos, key.size(), key) == 0)
      return cookies.substr(pos + key.size(), end - pos - key.size());
    pos = end;
  }
  return "";
}

}  // namespace

struct ViewerServer::Impl {
  ViewerOptions options;
  OutputFolder folder;
  httplib::Server http;
  std::thread thread;
  int port = 0;
  std::atomic<bool> stopping{false};
  std::atomic<int> waiting{0};  ///< version requests being held open
  /// Held-open requests at most: each takes one of cpp-httplib's 8 threads; beyond this the
  /// answer is immediate (the page then asks again after a second).
  static constexpr int kMaxWaiting = 4;

  explicit Impl(ViewerOptions o)
      : options(std::move(o)), folder(options.folder, options.point_budget, options.live_folder) {}

  /// /api/version?after=V&wait_s=S: answers at once when the version is not V, else when it
  /// changes or after S seconds (at most max_wait_s), whichever comes first. The folder's files
  /// are stat()ed every 100 ms while a request waits; nothing is read until one changed.
  nlohmann::json version(const httplib::Request& req) {
    const std::string after = req.get_param_value("after");
    double wait_s = 0;
    if (req.has_param("wait_s")) {
      const std::string w = req.get_param_value("wait_s");
      char* end = nullptr;
      wait_s = std::strtod(w.c_str(), &end);
      if (w.empty() || *end != '\0' || !(wait_s >= 0))
        throw ConfigError("wait_s '" + w + "' is not a number of seconds >= 0");
    }
    wait_s = std::min(wait_s, options.max_wait_s);
    struct Slot {
      std::atomic<int>& n;
      bool held;
      ~Slot() {
        if (held) --n;
      }
    } slot{waiting, ++waiting <= kMaxWaiting};
    if (!slot.held) {
      --waiting;
      wait_s = 0;
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
    for (;;) {
      const FolderStamps s = folder.stamps();
      if (after.empty() || s.combined() != after || stopping ||
          std::chrono::steady_clock::now() >= deadline)
        return folder.versionJson();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  /// The request may go on; otherwise `res` holds the refusal.
  bool admit(const httplib::Request& req, httplib::Response& res) {
    if (req.method != "GET" && req.method != "HEAD") {
      res.status = 405;
      res.set_header("Allow", "GET, HEAD");
      res.set_content("read-only: GET and HEAD only\n", "text/plain");
      return false;
    }
    // A loopback server answers loopback names only: a page elsewhere whose DNS name was
    // rebound to 127.0.0.1 cannot read the map through the visitor's browser.
    if (isLoopbackHost(options.host) && !isLoopbackHost(hostOf(req.get_header_value("Host")))) {
      res.status = 403;
      res.set_content("Host must be a loopback name\n", "text/plain");
      return false;
    }
    if (options.token.empty()) return true;
    std::string given = req.get_param_value("token");
    if (given.empty()) {
      const std::string auth = req.get_header_value("Authorization");
      if (auth.rfind("Bearer ", 0) == 0) given = auth.substr(7);
    }
    if (given.empty()) given = cookieToken(req);
    if (!constantTimeEqual(given, options.token)) {
      res.status = 401;
      res.set_content("a token is required (?token=...)\n", "text/plain");
      return false;
    }
    if (req.has_param("token"))
      res.set_header("Set-Cookie",
                     "mapfuse_token=" + options.token + "; Path=/; HttpOnly; SameSite=Strict");
    return true;
  }

  void serveFile(const std::string& root, const std::string& relative, httplib::Response& res) {
    try {
      const std::string real = resolveInside(root, relative);
      res.set_content(readFile(real), mimeOf(real).c_str());
      res.set_header("Cache-Control", "no-cache");
    } catch (const AccessError& e) {
      res.status = 404;
      res.set_content(std::string("not found: ") + e.what() + "\n", "text/plain");
    }
  }

  void json(httplib::Response& res, const nlohmann::json& j) {
    res.set_content(j.dump(), kJson);
    res.set_header("Cache-Control", "no-store");
  }

  void routes() {
    // SO_REUSEADDR only: cpp-httplib's default also sets SO_REUSEPORT, which would let a second
    // process bind the same port and receive a share of the connections.
    http.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const void*>(&yes), sizeof(yes));
    });
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      return admit(req, res) ? httplib::Server::HandlerResponse::Unhandled
                             : httplib::Server::HandlerResponse::Handled;
    });
    const std::string page = options.page_dir.empty() ? webResourceDir() : options.page_dir;
    const std::string three = options.three_dir.empty() ? threeJsDir() : options.three_dir;
    http.Get("/", [this, page](const httplib::Request&, httplib::Response& res) {
      serveFile(page, "index.html", res);
    });
    http.Get("/(viewer\\.js|viewer\\.css)",
             [this, page](const httplib::Request& req, httplib::Response& res) {
               serveFile(page, req.matches[1], res);
             });
    http.Get("/three/(.*)", [this, three](const httplib::Request& req, httplib::Response& res) {
      serveFile(three, req.matches[1], res);
    });
    http.Get("/api/report", [this](const httplib::Request&, httplib::Response& res) {
      json(res, folder.report());
    });
    http.Get("/api/version", [this](const httplib::Request& req, httplib::Response& res) {
      json(res, version(req));
    });
    http.Get("/api/trajectories", [this](const httplib::Request&, httplib::Response& res) {
      json(res, folder.trajectories());
    });
    http.Get("/api/links", [this](const httplib::Request&, httplib::Response& res) {
      json(res, folder.links());
    });
    http.Get("/api/scene", [this](const httplib::Request&, httplib::Response& res) {
      json(res, folder.scene());
    });
    http.Get("/api/map", [this](const httplib::Request& req, httplib::Response& res) {
      // ?since=V: only what changed since the map version the page holds (a delta).
      const auto payload = folder.mapPayload(req.get_param_value("since"));
      res.set_content(*payload, "application/octet-stream");
      res.set_header("Cache-Control", "no-store");
    });
    http.set_exception_handler(
        [](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
          std::string what = "unknown error";
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            what = e.what();
          } catch (...) {
          }
          logger().warn("viewer: {} {}: {}", req.method, req.path, what);
          // A bad parameter is the request's fault.
          try {
            std::rethrow_exception(ep);
          } catch (const ConfigError&) {
            res.status = 400;
            res.set_content(what + "\n", "text/plain");
            return;
          } catch (...) {
          }
          res.status = 500;
          res.set_content(what + "\n", "text/plain");
        });
  }
};

ViewerServer::ViewerServer(ViewerOptions options) {
  if (const std::string why = options.validate(); !why.empty()) throw ConfigError(why);
  impl_ = std::make_unique<Impl>(std::move(options));
  impl_->routes();
  // The map is read and encoded (and its up direction found) before the URL is given out, so
  // the first page load is quick.
  (void)impl_->folder.scene();
  const auto& o = impl_->options;
  if (o.port == 0)
    impl_->port = impl_->http.bind_to_any_port(o.host);
  else
    impl_->port = impl_->http.bind_to_port(o.host, o.port) ? o.port : -1;
  if (impl_->port <= 0)
    throw IoError("cannot listen on " + o.host + ":" + std::to_string(o.port) +
                  " (address in use or not this machine's)");
  impl_->thread = std::thread([this] { impl_->http.listen_after_bind(); });
}

ViewerServer::~ViewerServer() {
  stop();
}

int ViewerServer::port() const {
  return impl_->port;
}

std::string ViewerServer::url() const {
  const auto& o = impl_->options;
  const bool v6 = o.host.find(':') != std::string::npos;
  std::string host = o.host == "0.0.0.0" ? "127.0.0.1" : (v6 ? "[" + o.host + "]" : o.host);
  std::string u = "http://" + host + ":" + std::to_string(impl_->port) + "/";
  if (!o.token.empty()) u += "?token=" + o.token;
  return u;
}

void ViewerServer::stop() {
  if (!impl_) return;
  impl_->stopping = true;  // requests waiting for a new version answer now
  impl_->http.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace mapfuse::web
