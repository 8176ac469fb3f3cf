// 8 robots uploading at once to one server (synthetic data): nothing lost, no duplicates. The
// acknowledgement latency (median, 95th percentile) goes to the test log; it is not asserted
// (speed belongs to benchmarks, and the machine is shared).
#include <algorithm>
#include <cstdio>
#include <thread>

#include <gtest/gtest.h>

#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/map_server.hpp"
#include "mapfuse/test/support.hpp"
#include "net_test_support.hpp"

namespace mapfuse::net {
namespace {

TEST(Load, EightConcurrentUploadersLoseNothing) {
  constexpr int kRobots = 8, kKeyframes = 25;
  test::TempDir certs, store;
  std::vector<int> ids;
  for (int r = 1; r <= kRobots; ++r) ids.push_back(r);
  createDeploymentCertificates(certs.path(), ids);
  auto tls = [&](const std::string& name) {
    TlsOptions t;
    t.ca_file = (certs.path() / "ca.pem").string();
    t.cert_file = (certs.path() / (name + ".pem")).string();
    t.key_file = (certs.path() / (name + ".key")).string();
    return t;
  };
  MapServerOptions so;
  so.store_dir = store.path();
  so.tls = tls("server");
  so.expected_robots = kRobots;
  std::size_t fused_keyframes = 0;
  MapServer server(so, [&](std::vector<fusion::RobotUpload> uploads) {
    for (const auto& u : uploads) fused_keyframes += u.keyframes.size();
    return std::vector<std::string>{};
  });

  std::vector<UploadReport> reports(kRobots);
  std::vector<std::thread> threads;
  for (int r = 1; r <= kRobots; ++r)
    threads.emplace_back([&, r] {
      GrpcTransportOptions o;
      o.robot = r;
      o.server_address = "127.0.0.1:" + std::to_string(server.port());
      o.tls = tls(robotName(r));
      GrpcTransport t(o);
      t.upload(testing::syntheticUpload(r, kKeyframes, 60000));  // ~60 kB per keyframe
      reports[r - 1] = t.lastUpload();
    });
  for (auto& t : threads) t.join();

  ASSERT_TRUE(server.waitFused(60));
  EXPECT_EQ(fused_keyframes, static_cast<std::size_t>(kRobots * kKeyframes));
  const auto uploads = server.store().uploads();
  ASSERT_EQ(uploads.size(), static_cast<std::size_t>(kRobots));
  for (const auto& u : uploads) {
    EXPECT_TRUE(u.complete);
    EXPECT_EQ(u.keyframes, static_cast<std::uint32_t>(kKeyframes));
  }
  EXPECT_EQ(server.store().duplicateRows(), 0u);

  std::vector<double> latency;
  for (const auto& r : reports)
    latency.insert(latency.end(), r.ack_latency_ms.begin(), r.ack_latency_ms.end());
  ASSERT_EQ(latency.size(), static_cast<std::size_t>(kRobots * (kKeyframes + 1)));
  std::sort(latency.begin(), latency.end());
  const double median = latency[latency.size() / 2];
  const double p95 = latency[static_cast<std::size_t>(0.95 * static_cast<double>(latency.size()))];
  std::printf(
      "[load] %d uploaders x %d chunks of ~60 kB: ack latency median %.1f ms, p95 %.1f ms, "
      "max %.1f ms\n",
      kRobots, kKeyframes + 1, median, p95, latency.back());
  RecordProperty("ack_latency_median_ms", std::to_string(median));
  RecordProperty("ack_latency_p95_ms", std::to_string(p95));
}

}  // namespace
}  // namespace mapfuse::net
