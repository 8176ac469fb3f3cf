#include "mapfuse/render/virtual_display.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <vector>

#include "mapfuse/core/log.hpp"
#include "mapfuse/render/snapshot.hpp"

namespace mapfuse::render {

std::string findOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::istringstream dirs(path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const std::string candidate = dir + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

namespace {

/// Reads Xvfb's display number from `fd` (it writes "N\n" once it accepts connections).
std::string readDisplayNumber(int fd, int timeout_ms) {
  std::string text;
  char buf[32];
  while (text.find('\n') == std::string::npos) {
    pollfd p{fd, POLLIN, 0};
    const int ready = ::poll(&p, 1, timeout_ms);
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) return "";
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return "";  // Xvfb exited before it was ready
    text.append(buf, static_cast<std::size_t>(n));
  }
  text.resize(text.find('\n'));
  return !text.empty() && text.find_first_not_of("0123456789") == std::string::npos ? text : "";
}

void stop(pid_t pid) {
  ::kill(pid, SIGTERM);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
}

}  // namespace

std::unique_ptr<VirtualDisplay> VirtualDisplay::startIfNeeded() {
  const char* current = std::getenv("DISPLAY");
  if (current && *current) return nullptr;
  const std::string xvfb = findOnPath("Xvfb");
  if (xvfb.empty()) return nullptr;

  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw UnavailableError(std::string("cannot start Xvfb: pipe: ") + std::strerror(errno));
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw UnavailableError(std::string("cannot start Xvfb: fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // The child: Xvfb dies with mapfuse even when mapfuse is killed; its chatter goes nowhere.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::fcntl(fds[1], F_SETFD, 0);  // the write end stays open across exec
    const int devnull = ::open("/dev/null", O_RDWR);
    if (devnull >= 0) {
      ::dup2(devnull, STDIN_FILENO);
      ::dup2(devnull, STDOUT_FILENO);
      ::dup2(devnull, STDERR_FILENO);
    }
    // -noreset: Xvfb otherwise resets when its last client leaves and refuses connections
    // meanwhile (several renders one after another would fail).
    std::string fd = std::to_string(fds[1]);
    std::vector<const char*> argv = {"Xvfb",         "-displayfd", fd.c_str(), "-screen",  "0",
                                     "1280x1024x24", "-nolisten",  "tcp",      "-noreset", nullptr};
    ::execv(xvfb.c_str(), const_cast<char* const*>(argv.data()));
    ::_exit(127);
  }
  ::close(fds[1]);
  const std::string number = readDisplayNumber(fds[0], 20000);
  ::close(fds[0]);
  if (number.empty()) {
    stop(pid);
    throw NoDisplayError("no X display, and " + xvfb +
                         " did not start: set DISPLAY or run under `xvfb-run -a mapfuse ...`");
  }
  const std::string display = ":" + number;
  ::setenv("DISPLAY", display.c_str(), 1);
  logger().debug("no X display: started {} on {} (pid {})", xvfb, display, pid);
  return std::unique_ptr<VirtualDisplay>(new VirtualDisplay(pid, display));
}

VirtualDisplay::~VirtualDisplay() {
  ::unsetenv("DISPLAY");
  stop(pid_);
}

}  // namespace mapfuse::render
