#include "mapfuse/web/headless_browser.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>
#include <vector>

#include "mapfuse/core/error.hpp"
#include "mapfuse/web/access.hpp"

namespace mapfuse::web {
namespace fs = std::filesystem;

namespace {

std::string findExecutable(const std::string& name) {
  if (name.find('/') != std::string::npos) return access(name.c_str(), X_OK) == 0 ? name : "";
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  for (std::size_t start = 0; start <= p.size();) {
    const std::size_t end = std::min(p.find(':', start), p.size());
    const std::string candidate = p.substr(start, end - start) + "/" + name;
    if (access(candidate.c_str(), X_OK) == 0) return candidate;
    start = end + 1;
  }
  return "";
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

std::string decodeBase64(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::string out;
  out.reserve(text.size() * 3 / 4);
  unsigned int acc = 0;
  int bits = 0;
  for (char c : text) {
    if (c == '=' || c == '\n' || c == '\r') continue;
    const int v = value(c);
    if (v < 0) throw InputError("base64: unexpected character");
    acc = (acc << 6) | static_cast<unsigned int>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((acc >> bits) & 0xff);
    }
  }
  return out;
}

std::string browserUnavailableReason(const std::string& executable) {
  if (findExecutable(executable).empty())
    return "'" + executable + "' not found (Debian package chromium, in cmake/debian-packages.txt)";
  return "";
}

HeadlessBrowser::HeadlessBrowser(BrowserOptions options) : options_(std::move(options)) {
  const std::string exe = findExecutable(options_.executable);
  if (exe.empty()) throw UnavailableError(browserUnavailableReason(options_.executable));
  profile_dir_ = (fs::temp_directory_path() / ("mapfuse-chromium-" + randomToken())).string();
  fs::create_directories(profile_dir_);
  int to[2], from[2];
  if (pipe2(to, O_CLOEXEC) != 0 || pipe2(from, O_CLOEXEC) != 0)
    throw IoError("cannot create pipes for chromium");
  // Everything the browser would otherwise try on the network is switched off: the machine may
  // have none, and a test must not depend on it.
  std::vector<std::string> args = {exe,
                                   "--headless",
                                   "--no-sandbox",
                                   "--use-gl=swiftshader",
                                   "--enable-unsafe-swiftshader",
                                   "--ignore-gpu-blocklist",
                                   "--disable-background-networking",
                                   "--disable-component-update",
                                   "--disable-sync",
                                   "--disable-extensions",
                                   "--disable-default-apps",
                                   "--no-first-run",
                                   "--no-default-browser-check",
                                   "--hide-scrollbars",
                                   "--mute-audio",
                                   "--remote-debugging-pipe",
                                   "--user-data-dir=" + profile_dir_,
                                   "--window-size=" + std::to_string(options_.width_px) + "," +
                                       std::to_string(options_.height_px),
                                   "about:blank"};
  const std::string log = profile_dir_ + "/chromium.log";
  pid_ = fork();
  if (pid_ < 0) throw IoError("cannot start chromium (fork failed)");
  if (pid_ == 0) {
    setpgid(0, 0);  // its own process group: the GPU and renderer processes end with it
    // Out of the way first: when pipe2 handed out fds 3 and 4 themselves (a process with nothing
    // else open), dup2 onto the same number would keep O_CLOEXEC and Chromium would find its
    // pipes closed. F_DUPFD's copies are inheritable.
    const int in = fcntl(to[0], F_DUPFD, 10), out = fcntl(from[1], F_DUPFD, 10);
    dup2(in, 3);
    dup2(out, 4);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  setpgid(pid_, pid_);
  close(to[0]);
  close(from[1]);
  to_browser_ = to[1];
  from_browser_ = from[0];
}

HeadlessBrowser::~HeadlessBrowser() {
  if (pid_ > 0) {
    try {
      sendRaw(nlohmann::json{{"id", next_id_++}, {"method", "Browser.close"}}.dump());
    } catch (const Error&) {
    }
    const auto t0 = std::chrono::steady_clock::now();
    int status = 0;
    while (waitpid(pid_, &status, WNOHANG) == 0) {
      if (secondsSince(t0) > 5) {
        kill(-pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill(-pid_, SIGKILL);  // helpers of the group still alive, if any
  }
  if (to_browser_ >= 0) close(to_browser_);
  if (from_browser_ >= 0) close(from_browser_);
  std::error_code ec;
  if (!profile_dir_.empty()) fs::remove_all(profile_dir_, ec);
}

void HeadlessBrowser::sendRaw(const std::string& text) {
  std::string msg = text;
  msg.push_back('\0');
  // A browser that died must be an error here, not a SIGPIPE that ends the whole process.
  void (*old)(int) = std::signal(SIGPIPE, SIG_IGN);
  std::size_t done = 0;
  while (done < msg.size()) {
    const ssize_t n = write(to_browser_, msg.data() + done, msg.size() - done);
    if (n <= 0) {
      std::signal(SIGPIPE, old);
      throw IoError("chromium closed its DevTools pipe");
    }
    done += static_cast<std::size_t>(n);
  }
  std::signal(SIGPIPE, old);
}

std::string HeadlessBrowser::readMessage(double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    if (const auto nul = pending_.find('\0'); nul != std::string::npos) {
      std::string msg = pending_.substr(0, nul);
      pending_.erase(0, nul + 1);
      return msg;
    }
    const double left = timeout_s - secondsSince(t0);
    if (left <= 0)
      throw Error("chromium did not answer within " + std::to_string(timeout_s) + " s");
    pollfd p{from_browser_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left * 1000) + 1) <= 0) continue;
    char buf[65536];
    const ssize_t n = read(from_browser_, buf, sizeof(buf));
    if (n <= 0) throw IoError("chromium exited (its log: " + profile_dir_ + "/chromium.log)");
    pending_.append(buf, static_cast<std::size_t>(n));
  }
}

nlohmann::json HeadlessBrowser::call(const std::string& method, const nlohmann::json& params,
                                     bool in_page) {
  const int id = next_id_++;
  nlohmann::json msg{{"id", id}, {"method", method}, {"params", params}};
  if (in_page) {
    if (session_.empty()) throw Error("HeadlessBrowser: open() a page first");
    msg["sessionId"] = session_;
  }
  sendRaw(msg.dump());
  for (;;) {
    const nlohmann::json answer = nlohmann::json::parse(readMessage(options_.command_timeout_s));
    if (!answer.contains("id") || answer["id"] != id) continue;  // an event or another answer
    if (answer.contains("error"))
      throw Error("chromium: " + method + ": " + answer["error"].value("message", "error"));
    return answer.value("result", nlohmann::json::object());
  }
}

void HeadlessBrowser::open(const std::string& url) {
  const nlohmann::json target = call("Target.createTarget", {{"url", url}}, false);
  const nlohmann::json attached =
      call("Target.attachToTarget", {{"targetId", target["targetId"]}, {"flatten", true}}, false);
  session_ = attached["sessionId"].get<std::string>();
}

void HeadlessBrowser::navigate(const std::string& url) {
  const nlohmann::json r = call("Page.navigate", {{"url", url}}, true);
  if (r.contains("errorText") && !r["errorText"].get<std::string>().empty())
    throw Error("chromium: cannot open " + url + ": " + r["errorText"].get<std::string>());
}

nlohmann::json HeadlessBrowser::evaluate(const std::string& expression) {
  const nlohmann::json r =
      call("Runtime.evaluate",
           {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}}, true);
  if (r.contains("exceptionDetails")) {
    const auto& d = r["exceptionDetails"];
    std::string what = d.value("text", "exception");
    if (d.contains("exception") && d["exception"].contains("description"))
      what += ": " + d["exception"]["description"].get<std::string>();
    throw Error("page: " + expression + ": " + what);
  }
  return r["result"].value("value", nlohmann::json());
}

nlohmann::json HeadlessBrowser::waitFor(const std::string& expression, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    nlohmann::json v;
    try {
      v = evaluate(expression);
    } catch (const Error&) {
      // The page may not exist yet (document.body is null before the navigation commits).
      if (secondsSince(t0) > timeout_s) throw;
    }
    const bool truthy = !(v.is_null() || (v.is_boolean() && !v.get<bool>()) ||
                          (v.is_number() && v.get<double>() == 0) ||
                          (v.is_string() && v.get<std::string>().empty()));
    if (truthy) return v;
    if (secondsSince(t0) > timeout_s)
      throw Error("page: '" + expression + "' still false after " + std::to_string(timeout_s) +
                  " s");
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

double HeadlessBrowser::cpuSeconds() const {
  double total = 0;
  for (const auto& [kind, s] : cpuSecondsByProcess()) total += s;
  return total;
}

namespace {

/// What a Chromium process does, from its command line: "browser" (no --type), "renderer",
/// "gpu-process", "network" (the network service), "utility" (other services), "zygote", ...
std::string processKind(const fs::path& proc) {
  std::ifstream in(proc / "cmdline", std::ios::binary);
  const std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto value = [&](const std::string& flag) -> std::string {
    const auto at = cmd.find(flag);
    if (at == std::string::npos) return "";
    const auto start = at + flag.size();
    // Chromium rewrites its helpers' command lines into one space-separated string.
    return cmd.substr(start, cmd.find_first_of(std::string(" \0", 2), start) - start);
  };
  const std::string type = value("--type=");
  if (type.empty()) return "browser";
  if (type == "utility" && value("--utility-sub-type=").find("network") != std::string::npos)
    return "network";
  return type;
}

}  // namespace

std::map<std::string, double> HeadlessBrowser::cpuSecondsByProcess() const {
  const double tick = static_cast<double>(sysconf(_SC_CLK_TCK));
  std::map<std::string, double> by_kind;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "stat");
    std::string line;
    if (!std::getline(in, line)) continue;
    // "pid (comm) state ppid pgrp ...": fields after the command's closing parenthesis, where
    // utime and stime are the 12th and 13th.
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    std::string field;
    long long pgrp = 0, utime = 0, stime = 0;
    for (int i = 1; rest >> field && i <= 13; ++i) {
      if (i == 3) pgrp = std::atoll(field.c_str());
      if (i == 12) utime = std::atoll(field.c_str());
      if (i == 13) stime = std::atoll(field.c_str());
    }
    if (pgrp == pid_) by_kind[processKind(e.path())] += static_cast<double>(utime + stime) / tick;
  }
  return by_kind;
}

std::string HeadlessBrowser::screenshotPng() {
  const nlohmann::json r = call("Page.captureScreenshot", {{"format", "png"}}, true);
  return decodeBase64(r["data"].get<std::string>());
}

}  // namespace mapfuse::web
