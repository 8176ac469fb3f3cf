#include "mapfuse/test/fault_proxy.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <list>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

namespace mapfuse::test {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kPieceBytes = 16384;  ///< one read; at most the bucket's depth

sockaddr_in loopback(int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

/// A cap shared by every connection of one direction: `rate` bytes per second, `depth` at once.
class TokenBucket {
 public:
  TokenBucket(double rate, double depth) : rate_(rate), depth_(depth), tokens_(depth) {}
  /// Waits until `n` bytes (≤ depth) may pass; false when `abort` was set meanwhile.
  bool take(std::size_t n, const std::atomic<bool>& abort) {
    if (rate_ <= 0) return true;
    for (;;) {
      double wait_s = 0;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        const auto now = Clock::now();
        tokens_ =
            std::min(depth_, tokens_ + rate_ * std::chrono::duration<double>(now - last_).count());
        last_ = now;
        if (tokens_ >= static_cast<double>(n)) {
          tokens_ -= static_cast<double>(n);
          return true;
        }
        wait_s = (static_cast<double>(n) - tokens_) / rate_;
      }
      std::this_thread::sleep_for(seconds(std::min(wait_s, 0.05)));
      if (abort) return false;
    }
  }

 private:
  double rate_, depth_, tokens_;
  Clock::time_point last_ = Clock::now();
  std::mutex mutex_;
};

struct Piece {
  std::string data;
  Clock::time_point due;
};

/// One direction of one connection: a reader stamps what arrives, a writer sends it when due, so
/// that latency delays the bytes without limiting the throughput.
struct Pipe {
  int from = -1, to = -1;
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Piece> queue;
  bool eof = false;
  Clock::time_point last_due{};
  Clock::duration first_extra{};  ///< added to the first piece only
};

struct Connection {
  int client = -1, upstream = -1;
  Pipe up, down;  ///< client → target, target → client
  std::atomic<bool> closed{false};
  std::atomic<int> running{0};
  std::vector<std::thread> threads;

  void cut() {
    closed = true;
    ::shutdown(client, SHUT_RDWR);
    ::shutdown(upstream, SHUT_RDWR);
    for (Pipe* p : {&up, &down}) {
      std::lock_guard<std::mutex> lock(p->mutex);
      p->cv.notify_all();
    }
  }
  ~Connection() {
    cut();
    for (auto& t : threads) t.join();
    ::close(client);
    ::close(upstream);
  }
};

}  // namespace

std::string FaultProxyOptions::validate() const {
  in_addr a{};
  if (target_host != "localhost" &&
      (::inet_pton(AF_INET, target_host.c_str(), &a) != 1 || (ntohl(a.s_addr) >> 24) != 127))
    return "target '" + target_host + "' is not a loopback address (127.x.x.x or localhost)";
  if (target_port <= 0 || target_port > 65535) return "target port missing or out of range";
  if (latency_s < 0 || jitter_s < 0 || bytes_per_s < 0 || first_reply_delay_s < 0)
    return "negative latency, jitter, cap or first-reply delay";
  if (burst_bytes < static_cast<double>(kPieceBytes))
    return "burst_bytes must be at least " + std::to_string(kPieceBytes);
  for (const auto& o : outages)
    if (o.start_s < 0 || o.end_s <= o.start_s) return "an outage must have 0 <= start < end";
  return "";
}

FaultProxyOptions::Outage parseOutage(const std::string& text) {
  FaultProxyOptions::Outage o;
  const auto c1 = text.find(':');
  if (c1 == std::string::npos) throw std::invalid_argument("outage '" + text + "': START:END");
  const auto c2 = text.find(':', c1 + 1);
  o.start_s = std::stod(text.substr(0, c1));
  o.end_s =
      std::stod(text.substr(c1 + 1, c2 == std::string::npos ? std::string::npos : c2 - c1 - 1));
  if (c2 != std::string::npos) {
    const std::string mode = text.substr(c2 + 1);
    if (mode == "blackhole")
      o.mode = FaultProxyOptions::OutageMode::kBlackhole;
    else if (mode != "refuse")
      throw std::invalid_argument("outage '" + text + "': mode refuse or blackhole");
  }
  return o;
}

struct FaultProxy::Impl {
  FaultProxyOptions options;
  int listen_fd = -1, port = 0;
  Clock::time_point start = Clock::now();
  std::atomic<bool> stop{false}, manual_down{false}, is_down{false};
  std::atomic<std::size_t> forwarded{0}, refused{0}, cut{0};
  std::atomic<std::uint64_t> bytes{0};
  TokenBucket up_cap, down_cap;
  std::mutex rng_mutex;
  std::mt19937 rng;
  std::list<std::unique_ptr<Connection>> connections;  ///< acceptor thread only
  std::vector<int> held;                               ///< blackholed during an outage
  std::thread acceptor;

  explicit Impl(FaultProxyOptions o)
      : options(std::move(o)),
        up_cap(options.bytes_per_s, options.burst_bytes),
        down_cap(options.bytes_per_s, options.burst_bytes),
        rng(options.seed) {}

  /// The outage in force now, if any.
  const FaultProxyOptions::Outage* scheduledOutage() const {
    const double t = std::chrono::duration<double>(Clock::now() - start).count();
    for (const auto& o : options.outages)
      if (t >= o.start_s && t < o.end_s) return &o;
    return nullptr;
  }

  Clock::duration delay() {
    double d = options.latency_s;
    if (options.jitter_s > 0) {
      std::lock_guard<std::mutex> lock(rng_mutex);
      d += std::uniform_real_distribution<double>(0.0, options.jitter_s)(rng);
    }
    return seconds(d);
  }

  void read(Connection& c, Pipe& p) {
    std::string buffer(kPieceBytes, '\0');
    pollfd pfd{p.from, POLLIN, 0};
    while (!stop && !c.closed) {
      if (::poll(&pfd, 1, 50) <= 0) continue;
      const ssize_t n = ::read(p.from, buffer.data(), buffer.size());
      std::lock_guard<std::mutex> lock(p.mutex);
      if (n <= 0) {
        p.eof = true;
        p.cv.notify_all();
        return;
      }
      // Jitter never reorders: a piece is due no earlier than the one before it.
      p.last_due = std::max(p.last_due, Clock::now() + delay() + p.first_extra);
      p.first_extra = Clock::duration::zero();
      p.queue.push_back({buffer.substr(0, static_cast<std::size_t>(n)), p.last_due});
      p.cv.notify_all();
    }
  }

  void write(Connection& c, Pipe& p, TokenBucket& cap) {
    for (;;) {
      Piece piece;
      {
        std::unique_lock<std::mutex> lock(p.mutex);
        p.cv.wait(lock, [&] { return !p.queue.empty() || p.eof || c.closed || stop; });
        if (c.closed || stop) return;
        if (p.queue.empty()) break;  // eof and everything sent
        piece = std::move(p.queue.front());
        p.queue.pop_front();
      }
      while (Clock::now() < piece.due && !c.closed && !stop)
        std::this_thread::sleep_for(
            std::min<Clock::duration>(piece.due - Clock::now(), std::chrono::milliseconds(50)));
      if (!cap.take(piece.data.size(), c.closed)) return;
      for (std::size_t sent = 0; sent < piece.data.size();) {
        const ssize_t m =
            ::send(p.to, piece.data.data() + sent, piece.data.size() - sent, MSG_NOSIGNAL);
        if (m <= 0) return;
        sent += static_cast<std::size_t>(m);
      }
      bytes += piece.data.size();
    }
    ::shutdown(p.to, SHUT_WR);
  }

  void open(int client) {
    const int upstream = ::socket(AF_INET, SOCK_STREAM, 0);
    const sockaddr_in a = loopback(options.target_port);
    if (upstream < 0 ||
        ::connect(upstream, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) != 0) {
      ::close(client);
      if (upstream >= 0) ::close(upstream);
      ++refused;  // the target is down: the client sees its connection closed
      return;
    }
    const int one = 1;
    ::setsockopt(client, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    ::setsockopt(upstream, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
    auto c = std::make_unique<Connection>();
    c->client = client;
    c->upstream = upstream;
    c->up.from = c->down.to = client;
    c->up.to = c->down.from = upstream;
    c->down.first_extra = seconds(options.first_reply_delay_s);
    Connection* raw = c.get();
    auto run = [raw](auto f) {
      ++raw->running;
      return std::thread([raw, f] {
        f();
        --raw->running;
      });
    };
    c->threads.push_back(run([this, raw] { read(*raw, raw->up); }));
    c->threads.push_back(run([this, raw] { read(*raw, raw->down); }));
    c->threads.push_back(run([this, raw] { write(*raw, raw->up, up_cap); }));
    c->threads.push_back(run([this, raw] { write(*raw, raw->down, down_cap); }));
    connections.push_back(std::move(c));
    ++forwarded;
  }

  void acceptLoop() {
    pollfd pfd{listen_fd, POLLIN, 0};
    while (!stop) {
      const auto* outage = scheduledOutage();
      const bool now_down = manual_down || outage != nullptr;
      if (now_down && !is_down) {  // an outage starts: cut what is open
        cut += connections.size();
        connections.clear();
      }
      if (!now_down && is_down) {
        for (const int fd : held) ::close(fd);
        held.clear();
      }
      is_down = now_down;
      connections.remove_if([](const auto& c) { return c->running == 0; });
      if (::poll(&pfd, 1, 20) <= 0) continue;
      const int client = ::accept(listen_fd, nullptr, nullptr);
      if (client < 0) continue;
      if (!now_down) {
        open(client);
      } else {
        ++refused;
        if (outage != nullptr && outage->mode == FaultProxyOptions::OutageMode::kBlackhole)
          held.push_back(client);
        else
          ::close(client);
      }
    }
    connections.clear();
    for (const int fd : held) ::close(fd);
  }
};

FaultProxy::FaultProxy(FaultProxyOptions options) {
  if (const std::string why = options.validate(); !why.empty())
    throw std::runtime_error("fault proxy: " + why);
  impl_ = std::make_unique<Impl>(std::move(options));
  impl_->listen_fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  ::setsockopt(impl_->listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in a = loopback(impl_->options.listen_port);
  socklen_t len = sizeof(a);
  if (impl_->listen_fd < 0 ||
      ::bind(impl_->listen_fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::listen(impl_->listen_fd, 64) != 0 ||
      ::getsockname(impl_->listen_fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    if (impl_->listen_fd >= 0) ::close(impl_->listen_fd);
    throw std::runtime_error("fault proxy: cannot listen on 127.0.0.1:" +
                             std::to_string(impl_->options.listen_port));
  }
  impl_->port = ntohs(a.sin_port);
  impl_->start = Clock::now();
  impl_->acceptor = std::thread([this] { impl_->acceptLoop(); });
}

FaultProxy::~FaultProxy() {
  impl_->stop = true;
  impl_->acceptor.join();
  ::close(impl_->listen_fd);
}

int FaultProxy::port() const {
  return impl_->port;
}
std::size_t FaultProxy::forwarded() const {
  return impl_->forwarded;
}
std::size_t FaultProxy::refused() const {
  return impl_->refused;
}
std::size_t FaultProxy::cut() const {
  return impl_->cut;
}
std::uint64_t FaultProxy::bytes() const {
  return impl_->bytes;
}
bool FaultProxy::down() const {
  return impl_->manual_down || impl_->scheduledOutage() != nullptr;
}
void FaultProxy::setDown(bool down) {
  impl_->manual_down = down;
}

}  // namespace mapfuse::test
