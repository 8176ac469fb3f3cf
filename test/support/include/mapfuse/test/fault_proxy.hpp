#pragma once
// A userspace TCP fault proxy for tests and benchmarks (issue 27): listens on loopback, forwards
// every connection to a loopback target, and makes the link bad in a reproducible way: added
// latency (with seeded jitter), a bandwidth cap (a token bucket per direction, shared by all
// connections, like one radio link), and scheduled outages (existing connections are cut and new
// ones refused or held silent for given intervals). `mapfuse_test_proxy` is its command line.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace mapfuse::test {

struct FaultProxyOptions {
  std::string target_host = "127.0.0.1";  ///< must be a loopback address
  int target_port = 0;
  int listen_port = 0;  ///< on 127.0.0.1; 0 picks a free port
  /// Added to every byte's trip in each direction (s); a request and its answer get it twice.
  double latency_s = 0.0;
  double jitter_s = 0.0;  ///< uniform in [0, jitter_s) more per piece, seeded, order kept
  /// Cap per direction in bytes per second, shared by all connections (0: none).
  double bytes_per_s = 0.0;
  double burst_bytes = 16384;  ///< the token bucket's depth
  /// The target's first bytes on each connection (a TLS ServerHello) wait this much longer: the
  /// handshake of a server too busy to answer at once (s).
  double first_reply_delay_s = 0.0;
  enum class OutageMode {
    kRefuse,     ///< new connections are accepted and closed at once
    kBlackhole,  ///< new connections are accepted and hear nothing until the outage ends
  };
  struct Outage {
    double start_s = 0;  ///< since the proxy started
    double end_s = 0;
    OutageMode mode = OutageMode::kRefuse;
  };
  std::vector<Outage> outages;  ///< each cuts the connections open at its start
  unsigned seed = 1;

  /// "" when usable, else what is wrong.
  std::string validate() const;
};

class FaultProxy {
 public:
  /// Starts listening and forwarding; throws std::runtime_error when it cannot.
  explicit FaultProxy(FaultProxyOptions options);
  ~FaultProxy();  ///< stops, closes every connection
  FaultProxy(const FaultProxy&) = delete;
  FaultProxy& operator=(const FaultProxy&) = delete;

  int port() const;
  /// Connections forwarded to the target / refused or held during outages / cut by outages.
  std::size_t forwarded() const;
  std::size_t refused() const;
  std::size_t cut() const;
  std::uint64_t bytes() const;  ///< forwarded in both directions
  /// Whether an outage is in force now (scheduled, or set by setDown()).
  bool down() const;
  /// An outage by hand, from now until setDown(false) (mode kRefuse).
  void setDown(bool down);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// "START:END[:refuse|blackhole]" (seconds) → an outage; throws std::invalid_argument.
FaultProxyOptions::Outage parseOutage(const std::string& text);

}  // namespace mapfuse::test
