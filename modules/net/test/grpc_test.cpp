// Services on loopback (ports picked by the kernel): peer requests, uploads, resume, and the
// refusals: no certificate, another deployment's certificate, a forged robot id, malformed and
// oversized chunks, a truncated stream. After each refusal the server keeps serving.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "credentials_grpc.hpp"
#include "mapfuse.grpc.pb.h"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/net/download.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/map_server.hpp"
#include "mapfuse/test/support.hpp"
#include "net_test_support.hpp"

namespace mapfuse::net {
namespace {

using testing::FakeProvider;
using testing::quickRetries;
using testing::tlsFor;

class Services : public ::testing::Test {
 protected:
  void SetUp() override {
    createDeploymentCertificates(certs_.path(), {1, 2, 3});
    startServer();
  }
  void startServer(const std::string& listen_address = "127.0.0.1:0") {
    MapServerOptions o;
    o.listen_address = listen_address;
    o.store_dir = store_.path();
    o.out_dir = store_.path() / "out";
    o.tls = tlsFor(certs_.path(), "server");
    o.expected_robots = 2;
    server_ = std::make_unique<MapServer>(o, [this](std::vector<fusion::RobotUpload> u) {
      fused_ = std::move(u);
      return std::vector<std::string>{};
    });
  }
  std::string serverAddress() const { return "127.0.0.1:" + std::to_string(server_->port()); }
  GrpcTransportOptions robot(int id) {
    GrpcTransportOptions o;
    o.robot = id;
    o.server_address = server_ ? serverAddress() : "";
    o.tls = tlsFor(certs_.path(), robotName(id));
    o.server_retry = o.peer_retry = quickRetries();
    return o;
  }
  /// A raw MapServer stub with the given channel credentials options.
  std::unique_ptr<pb::MapServer::Stub> rawStub(const TlsOptions& tls) {
    return pb::MapServer::NewStub(makeChannel(serverAddress(), tls, kServerName));
  }

  test::TempDir certs_, store_;
  std::unique_ptr<MapServer> server_;
  std::vector<fusion::RobotUpload> fused_;
};

TEST_F(Services, PeerRequestsOverMutualTls) {
  auto o2 = robot(2);
  o2.listen_address = "127.0.0.1:0";
  GrpcTransport t2(o2);
  FakeProvider p2(2);
  t2.registerRobot(2, &p2);
  auto o1 = robot(1);
  o1.peers[2] = "127.0.0.1:" + std::to_string(t2.peerPort());
  GrpcTransport t1(o1);
  const auto keyframes = t1.requestKeyframes({1, 2, 5.0, 3, {}});
  ASSERT_EQ(keyframes.size(), 3u);
  EXPECT_EQ(keyframes[2].robot_id, 2);
  EXPECT_EQ(keyframes[2].depth, testing::syntheticKeyframe(2, 2, 3000, 2).depth);
  const auto summaries = t1.requestSummaries({1, 2, 5.0, 4});
  ASSERT_EQ(summaries.size(), 1u);
  EXPECT_EQ(summaries[0].index, 4);
  const auto traffic = t1.traffic();
  EXPECT_GT(traffic.by_robot.at(2).at("keyframes").bytes, 9000u);
  EXPECT_EQ(traffic.by_robot.at(1).at("requests").messages, 2u);
  // Robot 3 asking in robot 1's name: its certificate says 3.
  auto o3 = robot(3);
  o3.peers[2] = o1.peers[2];
  GrpcTransport t3(o3);
  EXPECT_THROW(t3.requestKeyframes({1, 2, 5.0, 3, {}}), ConfigError);
  EXPECT_THROW(t1.requestKeyframes({1, 3, 5.0, 3, {}}), UnavailableError) << "no address";
}

/// Counts its calls; provideKeyframes blocks until released when `hold` is set.
class HeldProvider : public FakeProvider {
 public:
  using FakeProvider::FakeProvider;
  std::vector<codec::EncodedKeyframe> provideKeyframes(const fusion::KeyframeRequest& r) override {
    ++calls;
    if (hold) {
      std::unique_lock<std::mutex> lock(m);
      cv.wait(lock, [&] { return released; });
    }
    auto out = FakeProvider::provideKeyframes(r);
    returned = true;
    return out;
  }
  void release() {
    {
      std::lock_guard<std::mutex> lock(m);
      released = true;
    }
    cv.notify_all();
  }
  std::atomic<int> calls{0};
  std::atomic<bool> hold{false}, returned{false};

 private:
  std::mutex m;
  std::condition_variable cv;
  bool released = false;
};

// A robot's run object unregisters itself (registerRobot(id, nullptr)) before it is destroyed
// while its agent keeps the port, e.g. waiting for its peers. The peer service went on calling
// the destroyed object: agent 1 of the distributed test died of a segmentation fault when the
// restarted agent 2 asked it for keyframes.
TEST_F(Services, APeerWhoseRunIsOverIsNeverCalledAgain) {
  auto o2 = robot(2);
  o2.listen_address = "127.0.0.1:0";
  GrpcTransport t2(o2);
  HeldProvider p2(2);
  t2.registerRobot(2, &p2);
  auto o1 = robot(1);
  o1.peers[2] = "127.0.0.1:" + std::to_string(t2.peerPort());
  o1.peer_retry.unreachable_wait_s = 0.5;
  GrpcTransport t1(o1);
  ASSERT_EQ(t1.requestKeyframes({1, 2, 5.0, 2, {}}).size(), 2u);
  ASSERT_EQ(p2.calls, 1);

  // Unregistering waits for a call in progress: once it returns, the provider may go away.
  p2.hold = true;
  std::thread asking([&] { t1.requestKeyframes({1, 2, 5.0, 2, {}}); });
  while (p2.calls < 2) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::thread releasing([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    p2.release();
  });
  t2.registerRobot(2, nullptr);
  EXPECT_TRUE(p2.returned) << "registerRobot(nullptr) returned while the provider was in use";
  asking.join();
  releasing.join();

  // Afterwards the peer is told the robot no longer answers; the provider is not called.
  EXPECT_THROW(t1.requestKeyframes({1, 2, 5.0, 2, {}}), UnavailableError);
  EXPECT_EQ(p2.calls, 2);
  EXPECT_NE(t2.peerPort(), 0) << "the port stays this robot's";
}

TEST_F(Services, UploadsAreStoredAndFused) {
  const auto u1 = testing::syntheticUpload(1, 4), u2 = testing::syntheticUpload(2, 6);
  GrpcTransport t1(robot(1)), t2(robot(2));
  t1.upload(u1);
  EXPECT_EQ(t1.lastUpload().chunks_sent, 5u);
  EXPECT_EQ(t1.lastUpload().ack_latency_ms.size(), 5u);
  t2.upload(u2);
  ASSERT_TRUE(server_->waitFused(30));
  ASSERT_EQ(fused_.size(), 2u);
  EXPECT_EQ(fused_[0].map.robot_id, 1);
  EXPECT_EQ(fused_[1].keyframes.size(), 6u);
  EXPECT_EQ(fused_[1].keyframes[5].color, u2.keyframes[5].color);
  EXPECT_EQ(server_->store().duplicateRows(), 0u);
  // The same upload again (a restarted agent): nothing is sent.
  t1.upload(u1);
  EXPECT_EQ(t1.lastUpload().chunks_sent, 0u);
}

TEST_F(Services, ResumesAfterServerRestartWithoutResending) {
  const auto chunks = splitUpload(testing::syntheticUpload(1, 9));
  GrpcTransport t1(robot(1));
  t1.sendChunks(std::vector<Chunk>(chunks.begin(), chunks.begin() + 4));  // the stream "died"
  server_.reset();                                                        // server gone ...
  startServer();  // ... and back, same store, new port
  auto o = robot(1);
  GrpcTransport again(o);
  const auto report = again.sendChunks(chunks);
  EXPECT_EQ(report.chunks_sent, chunks.size() - 4);
  EXPECT_EQ(server_->store().storedSeqs(1, chunks[0].upload_id).size(), chunks.size());
  EXPECT_EQ(server_->store().duplicateRows(), 0u);
}

TEST_F(Services, UploadWaitsForAServerThatIsDown) {
  // The server dies mid-upload (4 of 10 chunks stored) and is down while a restarted agent
  // starts sending; it comes back on the same port with the same store a few seconds later.
  // The agent must keep retrying through the outage (its 3 attempts per call are for other
  // failures, not for an unreachable server), then send only what is missing.
  const auto chunks = splitUpload(testing::syntheticUpload(1, 9));
  const std::string address = serverAddress();
  {
    GrpcTransport first(robot(1));
    first.sendChunks(std::vector<Chunk>(chunks.begin(), chunks.begin() + 4));
  }
  server_.reset();
  auto o = robot(1);
  o.server_address = address;
  o.server_retry.max_backoff_s = 1.0;
  GrpcTransport agent(o);
  UploadReport report;
  std::exception_ptr error;
  std::thread uploader([&] {
    try {
      report = agent.sendChunks(chunks);
    } catch (...) {
      error = std::current_exception();
    }
  });
  std::this_thread::sleep_for(std::chrono::seconds(3));
  startServer(address);
  uploader.join();
  if (error) {
    try {
      std::rethrow_exception(error);
    } catch (const std::exception& e) {
      FAIL() << "the upload gave up while the server was down: " << e.what();
    }
  }
  EXPECT_EQ(report.chunks_sent, chunks.size() - 4);
  EXPECT_EQ(server_->store().storedSeqs(1, chunks[0].upload_id).size(), chunks.size());
  EXPECT_EQ(server_->store().duplicateRows(), 0u);
}

TEST_F(Services, GivesUpOnAServerThatStaysDownWithAClearError) {
  const std::string address = serverAddress();
  server_.reset();
  auto o = robot(1);
  o.server_address = address;
  o.server_retry.unreachable_wait_s = 1.5;
  GrpcTransport agent(o);
  const auto chunks = splitUpload(testing::syntheticUpload(1, 2));
  try {
    agent.sendChunks(chunks);
    FAIL() << "no server, yet the upload succeeded";
  } catch (const UnavailableError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("still unreachable after"), std::string::npos) << what;
    EXPECT_NE(what.find(address), std::string::npos) << what;
    EXPECT_NE(what.find("the retry limit is 1.5 s"), std::string::npos) << what;
  }
}

TEST_F(Services, RefusesClientsWithoutValidCertificates) {
  pb::StatusRequest req;
  pb::ServerStatus reply;
  {  // TLS but no client certificate: reaches the service, which refuses it
    TlsOptions no_cert;
    no_cert.ca_file = (certs_.path() / "ca.pem").string();
    grpc::SslCredentialsOptions o;
    o.pem_root_certs = readFile(no_cert.ca_file);
    grpc::ChannelArguments args;
    args.SetSslTargetNameOverride(kServerName);
    auto stub = pb::MapServer::NewStub(
        grpc::CreateCustomChannel(serverAddress(), grpc::SslCredentials(o), args));
    grpc::ClientContext ctx;
    EXPECT_EQ(stub->Status(&ctx, req, &reply).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  }
  {  // a certificate of another deployment: the handshake fails
    test::TempDir other;
    createDeploymentCertificates(other.path(), {1});
    TlsOptions foreign = tlsFor(other.path(), "robot-1");
    foreign.ca_file = (certs_.path() / "ca.pem").string();
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    EXPECT_FALSE(rawStub(foreign)->Status(&ctx, req, &reply).ok());
  }
  {  // plaintext to a TLS server
    TlsOptions insecure;
    insecure.insecure = true;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    EXPECT_FALSE(rawStub(insecure)->Status(&ctx, req, &reply).ok());
  }
  // A robot's transport refuses a certificate that is not its own.
  auto o = robot(1);
  o.tls = tlsFor(certs_.path(), "robot-2");
  EXPECT_THROW(GrpcTransport{o}, ConfigError);
  // Still serving.
  grpc::ClientContext ctx;
  EXPECT_TRUE(rawStub(tlsFor(certs_.path(), "robot-1"))->Status(&ctx, req, &reply).ok());
}

TEST_F(Services, ForgedRobotIdIsRefused) {
  const auto chunks = splitUpload(testing::syntheticUpload(1, 3));
  GrpcTransport t2(robot(2));                        // robot 2's certificate
  EXPECT_THROW(t2.sendChunks(chunks), ConfigError);  // a configuration error, not retried
  EXPECT_TRUE(server_->store().uploads().empty());
}

TEST_F(Services, MalformedOversizedAndTruncatedStreams) {
  auto stub = rawStub(tlsFor(certs_.path(), "robot-1"));
  const auto chunks = splitUpload(testing::syntheticUpload(1, 5));
  auto send = [&](pb::UploadChunk m, std::size_t payload_size = 0) {
    if (payload_size) m.set_payload(std::string(payload_size, 'x'));
    m.set_crc32(crc32(m.payload()));
    grpc::ClientContext ctx;
    auto stream = stub->Upload(&ctx);
    stream->Write(m);
    stream->WritesDone();
    pb::ChunkAck ack;
    const bool got = stream->Read(&ack);
    const grpc::Status s = stream->Finish();
    return std::make_pair(got ? ack : pb::ChunkAck(), s);
  };
  pb::UploadChunk m;
  m.set_robot(1);
  m.set_upload_id(chunks[0].upload_id);
  m.set_seq(1);
  m.set_total(chunks[0].total);
  m.set_kind(pb::CHUNK_KEYFRAME);
  m.set_payload("\x0a\xff\xff\xff\xff garbage");
  auto [ack, status] = send(m);
  EXPECT_FALSE(ack.stored());
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // Bigger than our chunk limit (clear refusal) and than gRPC's limit.
  std::tie(ack, status) = send(m, kMaxChunkBytes + 1);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(ack.error().find("exceeds"), std::string::npos);
  std::tie(ack, status) = send(m, static_cast<std::size_t>(kMaxGrpcMessageBytes) + 1);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_TRUE(server_->store().uploads().empty());

  {  // truncated: two chunks, then the client vanishes
    grpc::ClientContext ctx;
    auto stream = stub->Upload(&ctx);
    for (int i = 0; i < 2; ++i) {
      pb::UploadChunk c;
      c.set_robot(1);
      c.set_upload_id(chunks[i].upload_id);
      c.set_seq(chunks[i].seq);
      c.set_total(chunks[i].total);
      c.set_kind(static_cast<pb::ChunkKind>(chunks[i].kind));
      c.set_payload(chunks[i].payload);
      c.set_crc32(crc32(chunks[i].payload));
      ASSERT_TRUE(stream->Write(c));
      pb::ChunkAck a;
      ASSERT_TRUE(stream->Read(&a));
      EXPECT_TRUE(a.stored());
    }
    ctx.TryCancel();
    (void)stream->Finish();
  }
  EXPECT_EQ(server_->store().storedSeqs(1, chunks[0].upload_id).size(), 2u);
  GrpcTransport t1(robot(1));
  EXPECT_EQ(t1.sendChunks(chunks).chunks_sent, chunks.size() - 2);
  EXPECT_EQ(server_->store().duplicateRows(), 0u);
}

TEST(Download, WritesTheFusedOutputsAtomically) {
  test::TempDir certs, store, got;
  createDeploymentCertificates(certs.path(), {1, 2});
  MapServerOptions o;
  o.store_dir = store.path();
  o.out_dir = store.path() / "out";
  o.tls = tlsFor(certs.path(), "server");
  o.expected_robots = 2;
  // The "fusion" writes a small report, a 2.5 MiB map (three 1 MiB pieces) and a nested file.
  std::string map(2621440 + 17, '\0');
  for (std::size_t k = 0; k < map.size(); ++k) map[k] = static_cast<char>(k * 131 % 251);
  MapServer server(o, [&](std::vector<fusion::RobotUpload> uploads) {
    std::filesystem::create_directories(o.out_dir / "snapshots");
    const std::vector<std::pair<std::string, std::string>> files{
        {"report.json", "{\"robots\": " + std::to_string(uploads.size()) + "}"},
        {"map.ply", map},
        {"snapshots/top.png", "png bytes"}};
    std::vector<std::string> written;
    for (const auto& [name, content] : files) {
      writeFileAtomically((o.out_dir / name).string(), content);
      written.push_back((o.out_dir / name).string());
    }
    return written;
  });
  DownloadOptions d;
  d.server_address = "127.0.0.1:" + std::to_string(server.port());
  d.tls = tlsFor(certs.path(), "robot-1");
  d.retry = quickRetries();
  // Before the fusion: a clear refusal, nothing written.
  try {
    downloadResults(d, got.path());
    FAIL() << "downloaded before the fusion";
  } catch (const UnavailableError& e) {
    EXPECT_NE(std::string(e.what()).find("not fused yet"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(std::filesystem::is_empty(got.path()));

  GrpcTransportOptions t1, t2;
  t1.robot = 1;
  t1.server_address = d.server_address;
  t1.tls = tlsFor(certs.path(), "robot-1");
  t2 = t1;
  t2.robot = 2;
  t2.tls = tlsFor(certs.path(), "robot-2");
  GrpcTransport(t1).upload(testing::syntheticUpload(1, 2));
  GrpcTransport(t2).upload(testing::syntheticUpload(2, 2));
  d.wait_for_fusion_s = 30;  // the fusion runs in the background: wait for it
  const DownloadReport report = downloadResults(d, got.path());
  ASSERT_EQ(report.files.size(), 3u);
  EXPECT_EQ(readFile((got.path() / "report.json").string()), "{\"robots\": 2}");
  EXPECT_EQ(readFile((got.path() / "map.ply").string()), map);
  EXPECT_EQ(readFile((got.path() / "snapshots" / "top.png").string()), "png bytes");
  EXPECT_EQ(report.bytes, map.size() + std::string("{\"robots\": 2}").size() + 9);
  for (const auto& entry : std::filesystem::recursive_directory_iterator(got.path()))
    EXPECT_EQ(entry.path().filename().string().rfind(".", 0), std::string::npos)
        << "temporary file left: " << entry.path();
}

TEST(Download, ReportsAFailedOrPartialFusionAtOnce) {
  // Issue 27: a server whose fusion failed was waited for until --wait-s ran out ("waiting for
  // the server's fusion (2 of 2 robots complete)"); now the download says why at once, and a
  // partial fusion gives its files and the outputs that failed.
  test::TempDir certs;
  createDeploymentCertificates(certs.path(), {1, 2});
  auto run = [&](const FuseFunction& fuse, const std::filesystem::path& out) {
    test::TempDir store;
    MapServerOptions o;
    o.store_dir = store.path();
    o.out_dir = store.path() / "out";
    o.tls = tlsFor(certs.path(), "server");
    o.expected_robots = 2;
    MapServer server(o, [&](std::vector<fusion::RobotUpload> u) {
      std::filesystem::create_directories(o.out_dir);
      writeFileAtomically((o.out_dir / "map.ply").string(), "ply");
      FuseResult r = fuse(std::move(u));
      r.outputs = {(o.out_dir / "map.ply").string()};
      return r;
    });
    for (const int r : {1, 2}) {
      GrpcTransportOptions t;
      t.robot = r;
      t.server_address = "127.0.0.1:" + std::to_string(server.port());
      t.tls = tlsFor(certs.path(), robotName(r));
      GrpcTransport(t).upload(testing::syntheticUpload(r, 2));
    }
    DownloadOptions d;
    d.server_address = "127.0.0.1:" + std::to_string(server.port());
    d.tls = tlsFor(certs.path(), "robot-1");
    d.retry = quickRetries();
    d.wait_for_fusion_s = 120;
    const auto t0 = std::chrono::steady_clock::now();
    std::string error;
    DownloadReport report;
    try {
      report = downloadResults(d, out);
    } catch (const UnavailableError& e) {
      error = e.what();
    }
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30)
        << "waited for a fusion that had failed";
    return std::make_pair(error, report);
  };
  test::TempDir got1, got2;
  const auto [error, none] = run(
      [](std::vector<fusion::RobotUpload>) -> FuseResult {
        throw UnavailableError("cannot render snapshots/top.png: no X display");
      },
      got1.path());
  EXPECT_NE(error.find("failed: cannot render snapshots/top.png: no X display"), std::string::npos)
      << error;
  EXPECT_TRUE(none.files.empty());
  const auto [no_error, partial] = run(
      [](std::vector<fusion::RobotUpload>) {
        FuseResult r;
        r.failed = {{"snapshots", "no X display"}};
        return r;
      },
      got2.path());
  EXPECT_TRUE(no_error.empty()) << no_error;
  ASSERT_EQ(partial.files.size(), 1u);
  EXPECT_EQ(readFile((got2.path() / "map.ply").string()), "ply");
  ASSERT_EQ(partial.failed.size(), 1u);
  EXPECT_EQ(partial.failed[0].name, "snapshots");
  EXPECT_EQ(partial.failed[0].reason, "no X display");
}

/// A server that answers DownloadResults with what the test wants (a hostile or broken one).
class FakeResults final : public pb::MapServer::Service {
 public:
  std::vector<pb::ResultPiece> pieces;
  grpc::Status Status(grpc::ServerContext*, const pb::StatusRequest*,
                      pb::ServerStatus* out) override {
    out->set_fused(true);
    return grpc::Status::OK;
  }
  grpc::Status DownloadResults(grpc::ServerContext*, const pb::ResultsRequest*,
                               grpc::ServerWriter<pb::ResultPiece>* writer) override {
    for (const auto& p : pieces) writer->Write(p);
    return grpc::Status::OK;
  }
};

TEST(Download, RefusesNamesOutsideTheFolderAndCutFiles) {
  FakeResults fake;
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&fake);
  const auto server = builder.BuildAndStart();
  ASSERT_GT(port, 0);
  test::TempDir root;
  const auto out = root.path() / "out";
  DownloadOptions d;
  d.server_address = "127.0.0.1:" + std::to_string(port);
  d.tls.insecure = true;
  d.retry = quickRetries();
  auto piece = [](const std::string& name, std::uint64_t offset, const std::string& data,
                  bool last) {
    pb::ResultPiece p;
    p.set_name(name);
    p.set_offset(offset);
    p.set_data(data);
    p.set_last(last);
    return p;
  };
  for (const std::string name : {"../escape.txt", "/tmp/abs.txt", "a/../../b.txt", ""}) {
    fake.pieces = {piece(name, 0, "x", true)};
    EXPECT_THROW(downloadResults(d, out), InputError) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(root.path() / "escape.txt"));
  // A file whose last piece never comes, and one with a gap: nothing of either is kept.
  fake.pieces = {piece("map.ply", 0, "abc", false)};
  EXPECT_THROW(downloadResults(d, out), InputError);
  fake.pieces = {piece("map.ply", 0, "abc", false), piece("map.ply", 5, "def", true)};
  EXPECT_THROW(downloadResults(d, out), InputError);
  EXPECT_TRUE(std::filesystem::is_empty(out));
  server->Shutdown();
}

TEST(Insecure, OnlyWhenAskedFor) {
  TlsOptions none;
  EXPECT_NE(none.validate(), "");
  none.insecure = true;
  EXPECT_EQ(none.validate(), "");
  test::TempDir store;
  MapServerOptions o;
  o.store_dir = store.path();
  o.tls = none;
  MapServer server(o);
  GrpcTransportOptions t;
  t.robot = 5;
  t.tls = none;
  t.server_address = "127.0.0.1:" + std::to_string(server.port());
  GrpcTransport robot(t);
  robot.upload(testing::syntheticUpload(5, 2));
  EXPECT_EQ(server.store().latestCompleteUploads().size(), 1u);
  EXPECT_FALSE(server.fuseNow().ok) << "no fusion configured";
}

}  // namespace
}  // namespace mapfuse::net
