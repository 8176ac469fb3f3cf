#include "mapfuse/bench/process.hpp"

#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <netinet/in.h>

#include <fcntl.h>

#include <cstring>
#include <thread>

#include "mapfuse/core/error.hpp"

extern char** environ;

namespace mapfuse::bench {
namespace fs = std::filesystem;

std::string selfExe() {
  return fs::read_symlink("/proc/self/exe").string();
}

int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw IoError("no socket for a free port");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  ::close(fd);
  if (port == 0) throw IoError("no free port on 127.0.0.1");
  return port;
}

std::string loopback(int port) {
  return "127.0.0.1:" + std::to_string(port);
}

std::vector<std::string> tlsArgs(const fs::path& certs, const std::string& who) {
  return {"--tls-ca",   (certs / "ca.pem").string(),
          "--tls-cert", (certs / (who + ".pem")).string(),
          "--tls-key",  (certs / (who + ".key")).string()};
}

Child::Child(const std::vector<std::string>& args, const fs::path& log) : log_(log) {
  if (args.empty()) throw ConfigError("a child process needs a program");
  name_ = fs::path(args[0]).filename().string() + (args.size() > 1 ? " " + args[1] : "");
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  std::vector<char*> argv;
  for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
  argv.push_back(nullptr);
  const int err = posix_spawn(&pid_, argv[0], &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  if (err != 0) {
    pid_ = -1;
    throw IoError("cannot start " + args[0] + ": " + std::strerror(err));
  }
  start_ = std::chrono::steady_clock::now();
}

Child::~Child() {
  stop();
}

void Child::reaped(int status) {
  exited_ = true;
  status_ = status;
  wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

bool Child::running() {
  if (exited_ || pid_ <= 0) return false;
  int status = 0;
  if (::waitpid(pid_, &status, WNOHANG) != pid_) return true;
  reaped(status);
  return false;
}

int Child::wait() {
  if (!exited_ && pid_ > 0) {
    int status = 0;
    if (::waitpid(pid_, &status, 0) == pid_) reaped(status);
  }
  return exited_ && WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
}

void Child::stop(std::chrono::milliseconds grace) {
  if (!running()) return;
  ::kill(pid_, SIGTERM);
  const auto end = std::chrono::steady_clock::now() + grace;
  while (running() && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (running()) ::kill(pid_, SIGKILL);
  wait();
}

bool Child::ok() const {
  return exited_ && WIFEXITED(status_) && WEXITSTATUS(status_) == 0;
}

void waitAll(std::vector<std::unique_ptr<Child>>& children, double timeout_s,
             const std::string& logs) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    bool any = false;
    for (auto& c : children) {
      if (c->running()) {
        any = true;
      } else if (!c->ok()) {
        throw IoError(c->name() + " failed: see its log in " + logs);
      }
    }
    if (!any) return;
    if (std::chrono::steady_clock::now() > end)
      throw IoError("the processes took longer than " + std::to_string(timeout_s) +
                    " s: see the logs in " + logs);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

void runToEnd(const std::vector<std::string>& args, const fs::path& log, double timeout_s) {
  std::vector<std::unique_ptr<Child>> one;
  one.push_back(std::make_unique<Child>(args, log));
  waitAll(one, timeout_s, log.string());
}

}  // namespace mapfuse::bench
