// Far ends that are slow, gone or restarted (issue 9, docs/distributed.md "Deadlines and
// retries"): a TLS handshake slower than gRPC's old 200 ms connect timeout, a peer that has
// exited (short wait, then asked once) while the server keeps its long wait, and a restarted
// agent whose upload the server already holds complete (it sends nothing more, not even the same
// upload, since the server may have fused and exited).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "mapfuse/core/error.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/map_server.hpp"
#include "mapfuse/net/outbox.hpp"
#include "mapfuse/test/fault_proxy.hpp"
#include "mapfuse/test/support.hpp"
#include "net_test_support.hpp"

namespace mapfuse::net {
namespace {

using testing::FakeProvider;
using testing::quickRetries;
using testing::tlsFor;

class Reconnect : public ::testing::Test {
 protected:
  void SetUp() override {
    createDeploymentCertificates(certs_.path(), {1, 2});
    startServer();
  }
  void startServer(const std::string& listen_address = "127.0.0.1:0") {
    MapServerOptions o;
    o.listen_address = listen_address;
    o.store_dir = store_.path();
    o.tls = tlsFor(certs_.path(), "server");
    server_ = std::make_unique<MapServer>(o);
  }
  std::string serverAddress() const { return "127.0.0.1:" + std::to_string(server_->port()); }
  GrpcTransportOptions robot(int id) {
    GrpcTransportOptions o;
    o.robot = id;
    o.server_address = serverAddress();
    o.tls = tlsFor(certs_.path(), robotName(id));
    o.server_retry = o.peer_retry = quickRetries();
    return o;
  }
  /// A loopback port where nothing listens (a peer service started and stopped).
  int deadPeerPort() {
    auto o = robot(2);
    o.listen_address = "127.0.0.1:0";
    GrpcTransport peer(o);
    FakeProvider provider(2);
    peer.registerRobot(2, &provider);
    return peer.peerPort();
  }

  test::TempDir certs_, store_;
  std::unique_ptr<MapServer> server_;
};

TEST_F(Reconnect, ConnectsThroughATlsHandshakeSlowerThanTwoSeconds) {
  // Every connection's handshake takes 3 s. With gRPC's connect timeout at 200 ms (and its
  // backoff capped at 2 s) every attempt was cut ("tcp handshaker shutdown") until the upload
  // gave up; the connect timeout is now 20 s.
  test::FaultProxyOptions p;
  p.target_port = server_->port();
  p.first_reply_delay_s = 3.0;  // the ServerHello of every connection
  test::FaultProxy proxy(p);
  auto o = robot(1);
  o.server_address = "127.0.0.1:" + std::to_string(proxy.port());
  o.server_retry.unreachable_wait_s = 12.0;
  GrpcTransport agent(o);
  const auto chunks = splitUpload(testing::syntheticUpload(1, 3));
  UploadReport report;
  try {
    report = agent.sendChunks(chunks);
  } catch (const UnavailableError& e) {
    FAIL() << "a slow handshake was taken as an unreachable server: " << e.what();
  }
  EXPECT_EQ(report.chunks_sent, chunks.size());
  EXPECT_EQ(server_->store().storedSeqs(1, chunks[0].upload_id).size(), chunks.size());
  EXPECT_GE(proxy.forwarded(), 1u);
}

TEST_F(Reconnect, APeerThatIsGoneGetsAShortWaitTheServerItsLongOne) {
  const int port = deadPeerPort();
  auto o = robot(1);
  o.peers[2] = "127.0.0.1:" + std::to_string(port);
  o.peer_retry.unreachable_wait_s = 1.0;
  o.peer_retry.max_backoff_s = 0.2;
  o.server_retry.max_backoff_s = 0.5;  // the server's wait stays quickRetries' 300 s
  GrpcTransport t1(o);
  // Robot 2 has exited: the first request waits the peer's second, then fails as "unavailable"
  // (the runner counts it as a failed link) ...
  try {
    t1.requestSummaries({1, 2, 5.0, 0});
    FAIL() << "a peer that is gone answered";
  } catch (const UnavailableError& e) {
    EXPECT_NE(std::string(e.what()).find("the retry limit is 1 s"), std::string::npos) << e.what();
  }
  // ... and every later one is asked once, without a wait of its own.
  for (int i = 0; i < 3; ++i) {
    try {
      t1.requestKeyframes({1, 2, 6.0 + i, 3, {}});
      FAIL() << "a peer that is gone answered";
    } catch (const UnavailableError& e) {
      EXPECT_NE(std::string(e.what()).find("asked once"), std::string::npos) << e.what();
    }
  }
  // The same transport still waits for its server: down for 3 s (longer than a peer's wait),
  // the upload completes when it is back.
  const std::string address = serverAddress();
  server_.reset();
  const auto chunks = splitUpload(testing::syntheticUpload(1, 3));
  UploadReport report;
  std::exception_ptr error;
  std::thread uploader([&] {
    try {
      report = t1.sendChunks(chunks);
    } catch (...) {
      error = std::current_exception();
    }
  });
  std::this_thread::sleep_for(std::chrono::seconds(3));
  startServer(address);
  uploader.join();
  EXPECT_FALSE(error) << "the upload used the peer's short wait";
  EXPECT_EQ(report.chunks_sent, chunks.size());
  // Robot 2 is restarted on its port: it is asked normally again (once gRPC has reconnected).
  auto o2 = robot(2);
  o2.listen_address = "127.0.0.1:" + std::to_string(port);
  GrpcTransport t2(o2);
  FakeProvider p2(2);
  t2.registerRobot(2, &p2);
  std::size_t answered = 0;
  for (int attempt = 0; attempt < 40 && answered == 0; ++attempt) {
    try {
      answered = t1.requestSummaries({1, 2, 9.0, 4}).size();
    } catch (const UnavailableError&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  }
  EXPECT_EQ(answered, 1u);
}

TEST_F(Reconnect, ARestartedAgentKnowsItsUploadIsComplete) {
  test::TempDir state1, state2;
  auto o1 = robot(1);
  o1.state_dir = state1.path();
  o1.peers[2] = "127.0.0.1:" + std::to_string(deadPeerPort());
  const auto u1 = testing::syntheticUpload(1, 4);
  const std::string id1 = splitUpload(u1).front().upload_id;
  {
    GrpcTransport first(o1);
    EXPECT_EQ(first.resumePreviousUpload(), "") << "a fresh state folder: the robot has to run";
    first.upload(u1);
  }
  {  // killed after its upload: the server holds it complete, so the robot need not run again
    GrpcTransport again(o1);
    EXPECT_EQ(again.resumePreviousUpload(), id1);
    // Run anyway, only to answer peers: it asks none itself, and another result is not sent.
    again.keepUpload(id1);
    EXPECT_THROW(again.requestSummaries({1, 2, 5.0, 0}), UnavailableError);
    again.upload(testing::syntheticUpload(1, 5));
    EXPECT_EQ(again.lastUpload().chunks_sent, 0u);
  }
  EXPECT_EQ(server_->store().uploads().size(), 1u);

  // Killed after its run, before its upload was sent (the server has 2 chunks of it): the
  // restarted agent sends the rest, and knows the upload is complete.
  const auto chunks2 = splitUpload(testing::syntheticUpload(2, 5));
  GrpcTransport(robot(2)).sendChunks({chunks2[0], chunks2[1]});
  Outbox(state2.path()).save(chunks2);
  auto o2 = robot(2);
  o2.state_dir = state2.path();
  {
    GrpcTransport again(o2);
    EXPECT_EQ(again.resumePreviousUpload(), chunks2.front().upload_id);
    EXPECT_EQ(again.lastUpload().chunks_sent, chunks2.size() - 2);
  }
  {
    GrpcTransport again(o2);  // once more: now from the record of what was sent
    EXPECT_EQ(again.resumePreviousUpload(), chunks2.front().upload_id);
  }
  EXPECT_EQ(server_->store().duplicateRows(), 0u);

  // A server with a new, empty store: the record is not enough, the robot runs again.
  server_.reset();
  std::filesystem::remove_all(store_.path());
  std::filesystem::create_directories(store_.path());
  startServer();
  o1.server_address = serverAddress();
  GrpcTransport fresh(o1);
  EXPECT_EQ(fresh.resumePreviousUpload(), "");
}

TEST_F(Reconnect, ARunOnlyToAnswerSendsNothingEvenItsOwnUploadAgain) {
  // The simulated distributed test's failure: agent 2 finished its run, was killed before the
  // server (crashed, restarted) held its upload, and the restarted agent sent it from its outbox
  // and ran again only to answer robot 1. Robot 1 then uploaded, the server fused and exited
  // (--exit-after-fuse), and the answering run, which asks nothing and so made the same upload,
  // sent it again: connection refused for the whole server wait.
  test::TempDir state;
  auto o = robot(2);
  o.state_dir = state.path();
  o.server_retry.unreachable_wait_s = 2.0;
  const auto u = testing::syntheticUpload(2, 4);
  const std::string id = splitUpload(u).front().upload_id;
  Outbox(state.path()).save(splitUpload(u));  // the killed process's finished run
  GrpcTransport again(o);
  ASSERT_EQ(again.resumePreviousUpload(), id);
  again.keepUpload(id);
  server_.reset();  // fused and exited while this robot answered
  try {
    again.upload(u);  // before the fix: waited 2 s for the server, then UnavailableError
  } catch (const UnavailableError& e) {
    FAIL() << "a run only to answer sent its upload again: " << e.what();
  }
  EXPECT_EQ(again.lastUpload().upload_id, id);
  EXPECT_EQ(again.lastUpload().chunks_sent, 0u);
  EXPECT_TRUE(Outbox(state.path()).pending().empty());
}

TEST_F(Reconnect, AgentsLeaveAServerThatFinishedOnPurpose) {
  // Issue 22, measured with net.distributed_script: robot 1 waited for its peer while the server
  // was down, its backoff grew to 5 s; the restarted server, holding every upload, fused and
  // exited between two of its attempts, and robot 1 retried "unreachable" for its whole linger
  // (10 minutes). Now the server says it is finishing and stays until every robot has heard it
  // (at most its grace); an agent that heard it leaves, and does not wait for it once it is gone.
  const std::string address = serverAddress();
  auto o1 = robot(1);
  o1.server_retry = RetryPolicy::server();
  o1.server_retry.initial_backoff_s = 2.5;  // the 5 s maximum after the second failure
  o1.server_retry.unreachable_wait_s = 120;
  GrpcTransport agent1(o1);
  agent1.sendChunks(splitUpload(testing::syntheticUpload(1, 2)));
  auto robotAt = [&](int id, const std::string& server_address) {
    GrpcTransportOptions t = robot(id);  // server_ is still up here
    t.server_address = server_address;
    return t;
  };
  auto o2 = robotAt(2, address);
  server_.reset();  // the server crashes while robot 1 waits for robot 2

  std::atomic<double> left_after_s{-1};
  const auto t0 = std::chrono::steady_clock::now();
  std::thread waiter([&] {
    EXPECT_TRUE(agent1.waitForPeers({2}, 120));
    left_after_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  });
  {  // meanwhile robot 2's upload reaches the store (through another instance of the server)
    MapServerOptions side;
    side.store_dir = store_.path();
    side.tls = tlsFor(certs_.path(), "server");
    MapServer other(side);
    auto side_robot = o2;
    side_robot.server_address = "127.0.0.1:" + std::to_string(other.port());
    GrpcTransport(side_robot).sendChunks(splitUpload(testing::syntheticUpload(2, 2)));
  }
  // Robot 1 failed at 0 and 2.5 s and sleeps until 7.5 s: the server restarts in between.
  std::this_thread::sleep_until(t0 + std::chrono::milliseconds(3500));
  MapServerOptions o;
  o.listen_address = address;
  o.store_dir = store_.path();
  o.tls = tlsFor(certs_.path(), "server");
  o.expected_robots = 2;
  auto server = std::make_unique<MapServer>(
      o, [](std::vector<fusion::RobotUpload>) { return std::vector<std::string>{}; });
  ASSERT_TRUE(server->waitFused(20));  // fuses at once: everything arrived before the restart
  const double fused_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Robot 2 waits for its peer too (an agent after its upload).
  GrpcTransport agent2(o2);
  std::thread waiter2([&] { EXPECT_TRUE(agent2.waitForPeers({1}, 120)); });
  const auto announced = std::chrono::steady_clock::now();
  EXPECT_TRUE(server->announceFinishing(20)) << "a robot was not told within the grace";
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - announced).count(),
            15);
  server.reset();  // exits
  waiter.join();
  waiter2.join();
  EXPECT_TRUE(agent1.serverFinishing());
  // Robot 1 left at its next attempt after the fusion, not after its linger (generous bounds:
  // a test, not a benchmark; the backoff is 5 s).
  EXPECT_GT(left_after_s, 0);
  EXPECT_LT(left_after_s - fused_s, 12) << "left " << left_after_s << " s after the start";
  // Told that the server finished, an agent does not wait for it once it is gone.
  const auto t1 = std::chrono::steady_clock::now();
  EXPECT_THROW(agent1.robotsDone(), UnavailableError);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 10);
}

TEST_F(Reconnect, UploadsThroughABadLink) {
  // A short variant of issue 27's bad radio link: 50 ms latency each way, a 2 Mbit/s cap and a
  // 2 s outage that starts while the upload streams (open connections cut, new ones refused).
  // The upload goes on after the outage, and the store holds every chunk once.
  test::FaultProxyOptions p;
  p.target_port = server_->port();
  p.latency_s = 0.05;
  p.bytes_per_s = 250e3;
  p.outages.push_back({1.0, 3.0, test::FaultProxyOptions::OutageMode::kRefuse});
  test::FaultProxy proxy(p);
  auto o = robot(1);
  o.server_address = "127.0.0.1:" + std::to_string(proxy.port());
  o.server_retry.unreachable_wait_s = 30;
  o.server_retry.max_attempts = 10;
  GrpcTransport agent(o);
  const auto chunks = splitUpload(testing::syntheticUpload(1, 20, 20000));  // ~400 kB
  const UploadReport report = agent.sendChunks(chunks);
  EXPECT_EQ(server_->store().storedSeqs(1, chunks[0].upload_id).size(), chunks.size());
  EXPECT_GE(proxy.cut(), 1u) << "the outage did not hit the upload";
  EXPECT_GE(report.attempts, 2u);
  EXPECT_GE(report.chunks_sent, chunks.size());
}

}  // namespace
}  // namespace mapfuse::net
