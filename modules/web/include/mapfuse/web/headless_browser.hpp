#pragma once
// A real browser for the viewer's tests and benchmark: headless Chromium (Debian `chromium`)
// driven over the DevTools protocol on a pipe (--remote-debugging-pipe: NUL-terminated JSON on
// the child's fds 3 and 4), so no WebSocket client and no open debugging port are needed.
// WebGL is drawn by SwiftShader (software), as on a machine without a GPU.
#include <sys/types.h>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

namespace mapfuse::web {

struct BrowserOptions {
  std::string executable = "chromium";
  int width_px = 1280;
  int height_px = 800;
  double command_timeout_s = 60;  ///< longest wait for one DevTools answer
};

/// "" when Chromium can be started here; otherwise why not.
std::string browserUnavailableReason(const std::string& executable = "chromium");

class HeadlessBrowser {
 public:
  /// Starts Chromium with a fresh profile folder (removed at the end). Throws UnavailableError.
  explicit HeadlessBrowser(BrowserOptions options = {});
  ~HeadlessBrowser();  ///< closes the browser (its process group, by id) and removes the profile
  HeadlessBrowser(const HeadlessBrowser&) = delete;
  HeadlessBrowser& operator=(const HeadlessBrowser&) = delete;

  /// Opens `url` in a new page, which later calls act on.
  void open(const std::string& url);
  /// Navigates the open page to `url` (its load goes on after this returns).
  void navigate(const std::string& url);
  /// The value of a JavaScript expression in the page (promises awaited); throws Error when it
  /// throws.
  nlohmann::json evaluate(const std::string& expression);
  /// Evaluates `expression` every 50 ms until it is truthy; returns that value, or throws
  /// Error after `timeout_s` naming the expression.
  nlohmann::json waitFor(const std::string& expression, double timeout_s);
  /// A PNG of the page's viewport.
  std::string screenshotPng();
  /// CPU seconds (user + system) used so far by the browser's processes (its process group:
  /// browser, renderer, GPU); those that already exited are not counted.
  double cpuSeconds() const;
  /// The same per kind of process: "browser", "renderer", "gpu-process" (WebGL: SwiftShader
  /// rasterises there), "network", "utility", "zygote".
  std::map<std::string, double> cpuSecondsByProcess() const;

 private:
  nlohmann::json call(const std::string& method, const nlohmann::json& params, bool in_page);
  void sendRaw(const std::string& text);
  std::string readMessage(double timeout_s);

  BrowserOptions options_;
  pid_t pid_ = -1;
  int to_browser_ = -1, from_browser_ = -1;
  std::string profile_dir_;
  std::string pending_;
  std::string session_;
  int next_id_ = 1;
};

/// Standard base64 (RFC 4648) decoding; throws InputError on a character outside the alphabet.
std::string decodeBase64(const std::string& text);

}  // namespace mapfuse::web
