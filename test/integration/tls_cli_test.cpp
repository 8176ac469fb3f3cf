// The program end to end on loopback (issue 26): a refused certificate makes `download` and
// `agent` exit 1 at once with one message, instead of retrying for the server wait.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include <gtest/gtest.h>

#include "cli_runner.hpp"

namespace mapfuse::test {
namespace {
namespace fs = std::filesystem;

/// `mapfuse serve` in the background (deployment `certs`), its pid and port; stopped by the
/// destructor with SIGTERM.
class BackgroundServer {
 public:
  BackgroundServer(const fs::path& dir, const fs::path& certs) : log_(dir / "serve.log") {
    const std::string tls = " --tls-ca " + (certs / "ca.pem").string() + " --tls-cert " +
                            (certs / "server.pem").string() + " --tls-key " +
                            (certs / "server.key").string();
    const auto r = runMapfuse("serve --listen 127.0.0.1:0 --robots 2 --store " +
                              (dir / "store").string() + " --out " + (dir / "out").string() + tls +
                              " > " + log_.string() + " 2>&1 & echo $!");
    pid_ = std::atoi(r.output.c_str());
    const std::regex listening("listening on port ([0-9]+)");
    for (int i = 0; i < 300 && port_ == 0; ++i) {
      std::ifstream in(log_);
      const std::string text((std::istreambuf_iterator<char>(in)), {});
      std::smatch m;
      if (std::regex_search(text, m, listening)) port_ = std::stoi(m[1]);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  ~BackgroundServer() {
    if (pid_ > 0) ::kill(pid_, SIGTERM);
  }
  int port() const { return port_; }

 private:
  fs::path log_;
  int pid_ = 0, port_ = 0;
};

std::string tlsOf(const fs::path& certs, const std::string& ca_dir_name, const std::string& name) {
  const fs::path ca = certs.parent_path() / ca_dir_name / "ca.pem";
  return " --tls-ca " + ca.string() + " --tls-cert " + (certs / (name + ".pem")).string() +
         " --tls-key " + (certs / (name + ".key")).string();
}

TEST(DistributedCli, ARefusedCertificateEndsDownloadAndAgentAtOnce) {
  TempDir w;
  ASSERT_EQ(runMapfuse("certs --out " + (w.path() / "a").string() + " --robots 1,2").exit_code, 0);
  ASSERT_EQ(runMapfuse("certs --out " + (w.path() / "b").string() + " --robots 1").exit_code, 0);
  BackgroundServer server(w.path(), w.path() / "a");
  ASSERT_GT(server.port(), 0) << "the server did not start";
  const std::string address = "127.0.0.1:" + std::to_string(server.port());
  auto timed = [](const std::string& args) {
    const auto t0 = std::chrono::steady_clock::now();
    const CliResult r = runMapfuse(args);
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30)
        << args;
    return r;
  };
  const std::string download = "download --server " + address +
                               " --wait-s 120 --server-wait-s 60 --out " +
                               (w.path() / "res").string();
  // Another deployment's certificate with this deployment's CA: this process's own check.
  auto r = timed(download + tlsOf(w.path() / "b", "a", "robot-1"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("is not signed by the CA in"), std::string::npos) << r.output;
  // Another deployment's files throughout: the server's certificate is not signed by our CA.
  r = timed(download + tlsOf(w.path() / "b", "b", "robot-1"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("the certificate of the server at " + address), std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("retry"), std::string::npos) << "retried: " << r.output;
  // An agent as robot 1 with robot 2's certificate.
  r = timed("agent " + (sourceDir() / "test/net/kitchen_two_robots_short.yaml").string() +
            " --robot 1 --server " + address + tlsOf(w.path() / "a", "a", "robot-2"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("is the certificate of robot 2, not of robot 1"), std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace mapfuse::test
