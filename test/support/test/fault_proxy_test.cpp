// The fault proxy on loopback: latency measured within tolerance, a cap respected over a
// transfer, an outage that cuts connections and refuses new ones until it ends, loopback only.
// Bounds are generous on the slow side (a shared machine), strict on the side the fault sets.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "mapfuse/test/fault_proxy.hpp"

namespace mapfuse::test {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

/// A loopback server that echoes (or only counts and checksums) what each connection sends.
class Server {
 public:
  explicit Server(bool echo) : echo_(echo) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(a);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    EXPECT_EQ(::listen(fd_, 16), 0);
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { loop(); });
  }
  ~Server() {
    stop_ = true;
    thread_.join();
    for (auto& t : handlers_) t.join();
    ::close(fd_);
  }
  int port() const { return port_; }
  std::uint64_t received() const { return received_; }
  std::uint64_t checksum() const { return checksum_; }

 private:
  void loop() {
    pollfd p{fd_, POLLIN, 0};
    while (!stop_) {
      if (::poll(&p, 1, 20) <= 0) continue;
      const int c = ::accept(fd_, nullptr, nullptr);
      if (c >= 0) handlers_.emplace_back([this, c] { handle(c); });
    }
  }
  void handle(int c) {
    char buf[16384];
    pollfd p{c, POLLIN, 0};
    while (!stop_) {
      if (::poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = ::read(c, buf, sizeof(buf));
      if (n <= 0) break;
      received_ += static_cast<std::uint64_t>(n);
      for (ssize_t i = 0; i < n; ++i)
        checksum_ = checksum_ * 31 + static_cast<unsigned char>(buf[i]);
      if (echo_) ::send(c, buf, static_cast<std::size_t>(n), MSG_NOSIGNAL);
    }
    ::close(c);
  }

  bool echo_;
  int fd_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> received_{0}, checksum_{0};  // one connection at a time here
  std::thread thread_;
  std::vector<std::thread> handlers_;
};

int connectTo(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  return fd;
}

/// Sends one byte and waits for its echo: the round trip in seconds, < 0 when the connection
/// was closed (or nothing came back within `timeout_s`).
double roundTrip(int fd, double timeout_s = 5) {
  const auto t0 = Clock::now();
  const char x = 'x';
  if (::send(fd, &x, 1, MSG_NOSIGNAL) != 1) return -1;
  pollfd p{fd, POLLIN, 0};
  if (::poll(&p, 1, static_cast<int>(timeout_s * 1000)) != 1) return -1;
  char y = 0;
  if (::read(fd, &y, 1) != 1 || y != x) return -1;
  return since(t0);
}

FaultProxyOptions to(const Server& s) {
  FaultProxyOptions o;
  o.target_port = s.port();
  return o;
}

TEST(FaultProxy, AddsItsLatencyInEachDirection) {
  Server echo(true);
  FaultProxyOptions o = to(echo);
  o.latency_s = 0.1;
  FaultProxy proxy(o);
  const int fd = connectTo(proxy.port());
  std::vector<double> trips;
  for (int i = 0; i < 5; ++i) trips.push_back(roundTrip(fd));
  ::close(fd);
  std::sort(trips.begin(), trips.end());
  EXPECT_GE(trips.front(), 0.195) << "a round trip crosses the proxy twice: 2 x 100 ms";
  EXPECT_LT(trips[2], 0.5) << "median round trip";
  EXPECT_EQ(proxy.forwarded(), 1u);
}

TEST(FaultProxy, RespectsItsCapOverATransfer) {
  Server sink(false);
  FaultProxyOptions o = to(sink);
  o.bytes_per_s = 200e3;
  o.burst_bytes = 16384;
  FaultProxy proxy(o);
  const int fd = connectTo(proxy.port());
  std::string data(400000, '\0');
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    data[i] = static_cast<char>((i * 7919) % 251);
    sum = sum * 31 + static_cast<unsigned char>(data[i]);
  }
  const auto t0 = Clock::now();
  for (std::size_t sent = 0; sent < data.size();) {
    const ssize_t n = ::send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    ASSERT_GT(n, 0);
    sent += static_cast<std::size_t>(n);
  }
  while (sink.received() < data.size() && since(t0) < 20)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const double s = since(t0);
  ::close(fd);
  EXPECT_EQ(sink.received(), data.size());
  EXPECT_EQ(sink.checksum(), sum) << "bytes changed or reordered";
  // (400 000 - 16 384 burst) / 200 000 B/s = 1.92 s at least; generous above.
  EXPECT_GE(s, 1.85) << "faster than the cap";
  EXPECT_LT(s, 6.0);
}

TEST(FaultProxy, AnOutageCutsConnectionsAndLaterOnesSucceed) {
  Server echo(true);
  FaultProxyOptions o = to(echo);
  o.outages.push_back({0.6, 1.4, FaultProxyOptions::OutageMode::kRefuse});
  const auto t0 = Clock::now();
  FaultProxy proxy(o);
  const int before = connectTo(proxy.port());
  EXPECT_GE(roundTrip(before), 0) << "up before the outage";
  std::this_thread::sleep_until(t0 + std::chrono::milliseconds(800));
  EXPECT_TRUE(proxy.down());
  EXPECT_LT(roundTrip(before, 1), 0) << "an open connection is cut when the outage starts";
  ::close(before);
  const int during = connectTo(proxy.port());
  EXPECT_LT(roundTrip(during, 1), 0) << "a new connection is refused during the outage";
  ::close(during);
  std::this_thread::sleep_until(t0 + std::chrono::milliseconds(1600));
  EXPECT_FALSE(proxy.down());
  const int after = connectTo(proxy.port());
  EXPECT_GE(roundTrip(after), 0) << "up again after the outage";
  ::close(after);
  EXPECT_EQ(proxy.forwarded(), 2u);
  EXPECT_GE(proxy.cut(), 1u);
  EXPECT_GE(proxy.refused(), 1u);
}

TEST(FaultProxy, ForwardsOnlyToLoopback) {
  FaultProxyOptions o;
  o.target_port = 9;
  o.target_host = "192.0.2.1";  // documentation range: never contacted, refused before
  EXPECT_NE(o.validate().find("not a loopback address"), std::string::npos);
  EXPECT_THROW(FaultProxy{o}, std::runtime_error);
  o.target_host = "127.0.0.1";
  EXPECT_EQ(o.validate(), "");
  EXPECT_EQ(parseOutage("2:5:blackhole").mode, FaultProxyOptions::OutageMode::kBlackhole);
  EXPECT_DOUBLE_EQ(parseOutage("2.5:5").end_s, 5.0);
  EXPECT_THROW(parseOutage("2"), std::invalid_argument);
}

}  // namespace
}  // namespace mapfuse::test
