#pragma once
// Child processes of the benchmarks that run `mapfuse serve`, `mapfuse agent`s and the fault
// proxy on loopback (bench live --transport grpc, bench badlink): one implementation of starting
// them, waiting for them and stopping them.
#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace mapfuse::bench {

/// This program's path (/proc/self/exe): the benchmarks start `mapfuse` sub-commands with it.
std::string selfExe();

/// A free TCP port on 127.0.0.1 (the kernel's pick, released again for a child to bind).
/// Throws IoError when there is none.
int freePort();

/// "127.0.0.1:PORT".
std::string loopback(int port);

/// --tls-ca/--tls-cert/--tls-key of `who` ("server", "robot-N") from a folder of certificates
/// made by `mapfuse certs` (net::createDeploymentCertificates).
std::vector<std::string> tlsArgs(const std::filesystem::path& certs, const std::string& who);

/// A child process: `args[0]` (a path) started with `args`, its stdout and stderr into `log`.
/// The log is truncated: each log file is one process of one run, so a log never mixes runs.
class Child {
 public:
  /// Throws IoError when it cannot be started.
  Child(const std::vector<std::string>& args, const std::filesystem::path& log);
  /// One that still runs is stopped (stop()).
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  /// Whether it still runs (reaps it once it has exited).
  bool running();
  /// Waits for it to exit; its exit code, or -1 when a signal ended it.
  int wait();
  /// SIGTERM (serve closes its store, the proxy its sockets), and SIGKILL when it has not exited
  /// `grace` later: a hung child must not hang the benchmark.
  void stop(std::chrono::milliseconds grace = std::chrono::seconds(5));
  /// It has exited with code 0.
  bool ok() const;
  /// From its start to its exit (0 while it runs).
  double wallSeconds() const { return wall_s_; }
  /// The program's file name and its first argument ("mapfuse serve"): for messages.
  const std::string& name() const { return name_; }
  const std::filesystem::path& log() const { return log_; }

 private:
  void reaped(int status);

  std::string name_;
  std::filesystem::path log_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = 0;
  double wall_s_ = 0.0;
  std::chrono::steady_clock::time_point start_;
};

/// Waits until every child has exited, at most `timeout_s`. The first that fails ends the wait
/// with an IoError naming it and `logs` (where to look); so does the timeout. The children are
/// left to their owner (dropping them stops those still running).
void waitAll(std::vector<std::unique_ptr<Child>>& children, double timeout_s,
             const std::string& logs);

/// Runs one child to its end (waitAll of one).
void runToEnd(const std::vector<std::string>& args, const std::filesystem::path& log,
              double timeout_s);

}  // namespace mapfuse::bench
