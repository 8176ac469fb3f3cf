// A refused certificate is a configuration error, reported at once with its own message (issue
// 26, docs/distributed.md "Certificates and TLS"), on loopback: a certificate of another CA, an
// expired one, a server certificate that --tls-ca did not sign, an address whose certificate is
// someone else's, a robot certificate used for another robot's id. Each fails within seconds
// (bounded by 30 s here so that a regression to the minutes-long retry cannot hang CI), the
// client with a ConfigError naming the cause, the server with a log line naming the rule and
// the caller.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <mutex>

#include <openssl/pem.h>
#include <openssl/x509.h>
#include <spdlog/sinks/base_sink.h>

#include "credentials_grpc.hpp"
#include "mapfuse.grpc.pb.h"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/net/download.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/map_server.hpp"
#include "mapfuse/test/support.hpp"
#include "net_test_support.hpp"

namespace mapfuse::net {
namespace {

namespace fs = std::filesystem;
using testing::FakeProvider;
using testing::quickRetries;
using testing::tlsFor;
using Clock = std::chrono::steady_clock;

/// The generous bound of every refusal here: seconds in practice, the old behaviour was minutes.
constexpr double kBoundS = 30.0;

/// Lines the project's logger writes while it lives.
class LogCapture {
 public:
  LogCapture() : sink_(std::make_shared<Sink>()) { logger().sinks().push_back(sink_); }
  ~LogCapture() {
    auto& sinks = logger().sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  std::string text() const { return sink_->text(); }

 private:
  class Sink : public spdlog::sinks::base_sink<std::mutex> {
   public:
    std::string text() {
      std::lock_guard<std::mutex> lock(mutex_);
      return text_;
    }

   protected:
    void sink_it_(const spdlog::details::log_msg& msg) override {
      text_.append(msg.payload.data(), msg.payload.size());
      text_ += '\n';
    }
    void flush_() override {}

   private:
    std::string text_;
  };
  std::shared_ptr<Sink> sink_;
};

/// `name`'s certificate of the deployment in `dir` re-signed by its CA with a validity that
/// ended a day ago, written with its key and the CA into `out`.
TlsOptions expiredCopy(const fs::path& dir, const std::string& name, const fs::path& out) {
  std::vector<std::string> texts;  // the memory BIOs read from these
  texts.reserve(2);
  auto read = [&texts](const fs::path& p) {
    texts.push_back(readFile(p.string()));
    return std::unique_ptr<BIO, decltype(&BIO_free)>(
        BIO_new_mem_buf(texts.back().data(), static_cast<int>(texts.back().size())), BIO_free);
  };
  std::unique_ptr<X509, decltype(&X509_free)> cert(
      PEM_read_bio_X509(read(dir / (name + ".pem")).get(), nullptr, nullptr, nullptr), X509_free);
  std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> ca_key(
      PEM_read_bio_PrivateKey(read(dir / "ca.key").get(), nullptr, nullptr, nullptr),
      EVP_PKEY_free);
  EXPECT_TRUE(cert && ca_key);
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -10L * 86400);
  X509_gmtime_adj(X509_getm_notAfter(cert.get()), -86400L);
  EXPECT_GT(X509_sign(cert.get(), ca_key.get(), EVP_sha256()), 0);
  std::unique_ptr<BIO, decltype(&BIO_free)> bio(BIO_new(BIO_s_mem()), BIO_free);
  PEM_write_bio_X509(bio.get(), cert.get());
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  fs::create_directories(out);
  writeFileAtomically((out / (name + ".pem")).string(),
                      std::string(data, static_cast<std::size_t>(n)));
  fs::copy_file(dir / (name + ".key"), out / (name + ".key"));
  fs::copy_file(dir / "ca.pem", out / "ca.pem");
  return tlsFor(out, name);
}

/// "YYYY-MM-DD" of now + `days`.
std::string dayOf(int days) {
  const std::time_t t = std::time(nullptr) + static_cast<std::time_t>(days) * 86400;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[16];
  std::strftime(buf, sizeof(buf), "%Y-%m-%d", &tm);
  return buf;
}

class TlsRefusals : public ::testing::Test {
 protected:
  void SetUp() override {
    createDeploymentCertificates(certs_.path(), {1, 2});
    createDeploymentCertificates(other_.path(), {1});
    MapServerOptions o;
    o.store_dir = store_.path();
    o.out_dir = store_.path() / "out";
    o.tls = tlsFor(certs_.path(), "server");
    server_ = std::make_unique<MapServer>(o);
  }
  std::string serverAddress() const { return "127.0.0.1:" + std::to_string(server_->port()); }

  /// downloadResults with `tls`; returns the ConfigError's message ("" when none) and checks the
  /// bound.
  std::string downloadError(const TlsOptions& tls, const std::string& address = "") {
    DownloadOptions o;
    o.server_address = address.empty() ? serverAddress() : address;
    o.tls = tls;
    o.retry = quickRetries();
    o.retry.unreachable_wait_s = 60;  // a regression waits this out and fails the bound
    o.wait_for_fusion_s = 60;
    const auto t0 = Clock::now();
    std::string message;
    try {
      downloadResults(o, out_.path());
    } catch (const ConfigError& e) {
      message = e.what();
    } catch (const Error& e) {
      ADD_FAILURE() << "not a ConfigError: " << e.what();
    }
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), kBoundS) << message;
    return message;
  }

  /// One Status call on a channel made with `tls` as it is (no local checks).
  grpc::Status rawStatus(const TlsOptions& tls) {
    auto stub = pb::MapServer::NewStub(makeChannel(serverAddress(), tls, kServerName));
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    pb::ServerStatus reply;
    return stub->Status(&ctx, pb::StatusRequest(), &reply);
  }

  test::TempDir certs_, other_, store_, out_, work_;
  std::unique_ptr<MapServer> server_;
};

TEST_F(TlsRefusals, ACertificateOfAnotherCa) {
  TlsOptions foreign = tlsFor(other_.path(), "robot-1");
  foreign.ca_file = (certs_.path() / "ca.pem").string();
  // This process's own files tell it before any connection.
  EXPECT_NE(downloadError(foreign).find("is not signed by the CA in " + foreign.ca_file),
            std::string::npos);
  auto o = GrpcTransportOptions();
  o.robot = 1;
  o.tls = foreign;
  EXPECT_THROW(GrpcTransport{o}, ConfigError);

  // The server refuses it with the reason, which reaches the caller, and logs whom it refused.
  LogCapture log;
  const grpc::Status s = rawStatus(foreign);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_NE(s.error_message().find("not signed by the deployment CA"), std::string::npos)
      << s.error_message();
  EXPECT_NE(log.text().find("server: refused status from ipv4:127.0.0.1:"), std::string::npos)
      << log.text();
  EXPECT_NE(log.text().find("certificate CN robot-1, serial "), std::string::npos) << log.text();
  EXPECT_NE(log.text().find("not signed by the deployment CA"), std::string::npos) << log.text();

  // A client whose CA file also holds the other CA passes its own checks; the server's refusal
  // is then its ConfigError, at once.
  const fs::path bundle = work_.path() / "both.pem";
  writeFileAtomically(bundle.string(), readFile((certs_.path() / "ca.pem").string()) +
                                           readFile((other_.path() / "ca.pem").string()));
  TlsOptions bundled = tlsFor(other_.path(), "robot-1");
  bundled.ca_file = bundle.string();
  const std::string m = downloadError(bundled);
  EXPECT_NE(m.find("refused: the server refused this process's certificate"), std::string::npos)
      << m;
  EXPECT_NE(m.find("not signed by the deployment CA"), std::string::npos) << m;
}

TEST_F(TlsRefusals, AnExpiredCertificate) {
  const TlsOptions expired = expiredCopy(certs_.path(), "robot-1", work_.path() / "expired");
  const std::string m = downloadError(expired);
  EXPECT_NE(m.find(expired.cert_file + " (--tls-cert) expired on " + dayOf(-1)), std::string::npos)
      << m;
  LogCapture log;
  const grpc::Status s = rawStatus(expired);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_NE(s.error_message().find("expired on " + dayOf(-1)), std::string::npos)
      << s.error_message();
  EXPECT_NE(log.text().find("CN robot-1, serial"), std::string::npos) << log.text();
  EXPECT_NE(log.text().find("expired on"), std::string::npos) << log.text();
  // A server with an expired certificate does not start.
  MapServerOptions o;
  o.store_dir = work_.path() / "store2";
  o.tls = expiredCopy(certs_.path(), "server", work_.path() / "expired_server");
  try {
    MapServer expired_server(o);
    ADD_FAILURE() << "started with an expired certificate";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("expired on"), std::string::npos) << e.what();
  }
}

TEST_F(TlsRefusals, AServerCertificateNotSignedByTheGivenCa) {
  // This process's files are consistent (another deployment's CA and certificate), the server's
  // certificate is not signed by that CA: found by the handshake of our own after the first
  // failed call, reported at once.
  const TlsOptions other = tlsFor(other_.path(), "robot-1");
  const std::string m = downloadError(other);
  EXPECT_NE(
      m.find("the certificate of the server at " + serverAddress() + " (CN mapfuse-server, serial"),
      std::string::npos)
      << m;
  EXPECT_NE(m.find("is not signed by the CA in " + other.ca_file + " (--tls-ca)"),
            std::string::npos)
      << m;
  // An agent says so when it starts, before its robot's run.
  GrpcTransportOptions o;
  o.robot = 1;
  o.server_address = serverAddress();
  o.tls = other;
  GrpcTransport agent(o);
  const auto t0 = Clock::now();
  EXPECT_THROW(agent.checkServerTls(), ConfigError);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), kBoundS);
  // Its upload too, had it started anyway.
  o.server_retry = quickRetries();
  o.server_retry.unreachable_wait_s = 60;
  GrpcTransport uploader(o);
  EXPECT_THROW(uploader.sendChunks(splitUpload(testing::syntheticUpload(1, 2))), ConfigError);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), kBoundS);
}

TEST_F(TlsRefusals, AnAddressWhoseCertificateIsSomeoneElses) {
  // `download --server` given robot 2's peer service instead of the server.
  GrpcTransportOptions o;
  o.robot = 2;
  o.listen_address = "127.0.0.1:0";
  o.tls = tlsFor(certs_.path(), "robot-2");
  GrpcTransport robot2(o);
  FakeProvider provider(2);
  robot2.registerRobot(2, &provider);
  const std::string peer = "127.0.0.1:" + std::to_string(robot2.peerPort());
  const std::string m = downloadError(tlsFor(certs_.path(), "robot-1"), peer);
  EXPECT_NE(m.find("the certificate at this address is that of robot-2, not of mapfuse-server: "
                   "is the address that of the server"),
            std::string::npos)
      << m;
}

TEST_F(TlsRefusals, ARobotCertificateUsedForAnotherRobotsId) {
  // An agent refuses to start as robot 1 with robot 2's certificate.
  GrpcTransportOptions o;
  o.robot = 1;
  o.server_address = serverAddress();
  o.tls = tlsFor(certs_.path(), "robot-2");
  try {
    GrpcTransport t{o};
    ADD_FAILURE() << "robot 1 started with robot 2's certificate";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("is the certificate of robot 2, not of robot 1"),
              std::string::npos)
        << e.what();
  }
  // Robot 2 sending robot 1's upload: the server refuses it, says why, and logs the rule.
  o.robot = 2;
  o.server_retry = quickRetries();
  GrpcTransport robot2(o);
  LogCapture log;
  const auto t0 = Clock::now();
  try {
    robot2.sendChunks(splitUpload(testing::syntheticUpload(1, 2)));
    ADD_FAILURE() << "robot 2 uploaded as robot 1";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("refused: certificate of robot 2 cannot act as robot 1"),
              std::string::npos)
        << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), kBoundS);
  EXPECT_NE(log.text().find("a robot certificate used for another robot's id (its certificate "
                            "is robot 2, the message says robot 1)"),
            std::string::npos)
      << log.text();
  EXPECT_TRUE(server_->store().uploads().empty());
}

TEST_F(TlsRefusals, AServerWithoutTls) {
  test::TempDir store;
  MapServerOptions o;
  o.store_dir = store.path();
  o.tls.insecure = true;
  MapServer plaintext(o);
  const std::string address = "127.0.0.1:" + std::to_string(plaintext.port());
  const std::string m = downloadError(tlsFor(certs_.path(), "robot-1"), address);
  EXPECT_NE(
      m.find("the server at " + address + " does not speak TLS (was it started with --insecure?)"),
      std::string::npos)
      << m;
}

TEST_F(TlsRefusals, AServerThatRefusesOurCertificateInTheHandshake) {
  // A server whose TLS layer itself checks client certificates (gRPC's own verification, as
  // mapfuse servers did before; they now check each call instead) closes the connection right
  // after the handshake, without an alert, which gRPC reports as "unavailable" (Socket closed).
  // The handshake of our own sees it happen twice in a row and says so.
  grpc::SslServerCredentialsOptions so(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  so.pem_root_certs = readFile((certs_.path() / "ca.pem").string());
  so.pem_key_cert_pairs.push_back({readFile((certs_.path() / "server.key").string()),
                                   readFile((certs_.path() / "server.pem").string())});
  pb::MapServer::Service unimplemented;
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::SslServerCredentials(so), &port);
  builder.RegisterService(&unimplemented);
  const auto strict = builder.BuildAndStart();
  ASSERT_TRUE(strict && port > 0);
  // Our CA file holds both CAs, so our own checks pass and the server's certificate verifies.
  const fs::path bundle = work_.path() / "both.pem";
  writeFileAtomically(bundle.string(), readFile((certs_.path() / "ca.pem").string()) +
                                           readFile((other_.path() / "ca.pem").string()));
  TlsOptions bundled = tlsFor(other_.path(), "robot-1");
  bundled.ca_file = bundle.string();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  const std::string m = downloadError(bundled, address);
  EXPECT_NE(m.find("the server at " + address +
                   " completed the TLS handshake and then closed the connection at once, twice: "
                   "it refuses this process's certificate " +
                   bundled.cert_file),
            std::string::npos)
      << m;
  strict->Shutdown();
}

}  // namespace
}  // namespace mapfuse::net
