// The benchmarks' child processes: exit codes, logs, stopping, waiting, loopback ports.
#include "mapfuse/bench/process.hpp"

#include <sys/socket.h>
#include <unistd.h>

#include <netinet/in.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/test/support.hpp"

namespace mapfuse::bench {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> sh(const std::string& script) {
  return {"/bin/sh", "-c", script};
}

TEST(Child, GivesItsExitCodeAndItsOutputGoesToItsLog) {
  test::TempDir dir;
  Child c(sh("echo out; echo err >&2; exit 3"), dir / "c.log");
  EXPECT_EQ(c.wait(), 3);
  EXPECT_FALSE(c.ok());
  EXPECT_FALSE(c.running());
  EXPECT_EQ(slurp(dir / "c.log"), "out\nerr\n");
  EXPECT_EQ(c.name(), "sh -c");
}

TEST(Child, TruncatesAnEarlierLogSoALogIsOneRun) {
  test::TempDir dir;
  std::ofstream(dir / "c.log") << "an earlier run's lines\n";
  Child c(sh("echo this run"), dir / "c.log");
  EXPECT_EQ(c.wait(), 0);
  EXPECT_TRUE(c.ok());
  EXPECT_EQ(slurp(dir / "c.log"), "this run\n");
}

TEST(Child, DroppedWhileRunningItIsAskedToStopWithSigterm) {
  test::TempDir dir;
  const auto mark = dir / "terminated";
  {
    Child c(
        sh("trap 'echo term > " + mark.string() + "; exit 0' TERM; while :; do sleep 0.05; done"),
        dir / "c.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the trap is set
    EXPECT_TRUE(c.running());
  }
  EXPECT_EQ(slurp(mark), "term\n");
}

TEST(Child, OneThatIgnoresSigtermIsKilledAfterTheGrace) {
  test::TempDir dir;
  Child c(sh("trap '' TERM; while :; do sleep 0.05; done"), dir / "c.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto start = std::chrono::steady_clock::now();
  c.stop(std::chrono::milliseconds(200));
  EXPECT_FALSE(c.running());
  EXPECT_EQ(c.wait(), -1);  // ended by a signal
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  EXPECT_GT(c.wallSeconds(), 0.0);
}

TEST(Child, AProgramThatDoesNotExistIsAnError) {
  test::TempDir dir;
  EXPECT_THROW(Child({(dir / "no-such-program").string()}, dir / "c.log"), IoError);
}

TEST(WaitAll, TheFirstFailureEndsTheWaitAndNamesTheChild) {
  test::TempDir dir;
  std::vector<std::unique_ptr<Child>> children;
  children.push_back(std::make_unique<Child>(sh("sleep 30"), dir / "a.log"));
  children.push_back(std::make_unique<Child>(sh("exit 1"), dir / "b.log"));
  try {
    waitAll(children, 20.0, dir.path().string());
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("sh -c failed"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(dir.path().string()), std::string::npos) << e.what();
  }
  EXPECT_TRUE(children[0]->running());  // left to its owner, stopped when dropped
}

TEST(WaitAll, ReturnsWhenEveryChildHasEndedWellAndStopsWaitingAtTheTimeout) {
  test::TempDir dir;
  std::vector<std::unique_ptr<Child>> done;
  done.push_back(std::make_unique<Child>(sh("exit 0"), dir / "a.log"));
  done.push_back(std::make_unique<Child>(sh("sleep 0.2"), dir / "b.log"));
  EXPECT_NO_THROW(waitAll(done, 20.0, "logs"));
  std::vector<std::unique_ptr<Child>> slow;
  slow.push_back(std::make_unique<Child>(sh("sleep 30"), dir / "c.log"));
  EXPECT_THROW(waitAll(slow, 0.3, "logs"), IoError);
}

TEST(FreePort, IsALoopbackPortThatCanBeBound) {
  const int port = freePort();
  ASSERT_GT(port, 0);
  ASSERT_LT(port, 65536);
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ::close(fd);
  EXPECT_EQ(loopback(port), "127.0.0.1:" + std::to_string(port));
}

TEST(TlsArgs, NameTheCertificatesOfOneProcess) {
  const auto args = tlsArgs("/c", "robot-2");
  EXPECT_EQ(args, (std::vector<std::string>{"--tls-ca", "/c/ca.pem", "--tls-cert", "/c/robot-2.pem",
                                            "--tls-key", "/c/robot-2.key"}));
}

}  // namespace
}  // namespace mapfuse::bench
