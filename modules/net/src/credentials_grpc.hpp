#pragma once
// gRPC credentials from TlsOptions, and the caller's identity on the server side.
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "mapfuse/net/chunks.hpp"
#include "mapfuse/net/credentials.hpp"

namespace mapfuse::net {

/// TLS with the server's certificate (or insecure). The handshake asks for the client's
/// certificate and proves the client holds its key, but leaves checking it against the CA to
/// CallerCheck on every call: a refusal then reaches the caller with its reason, and the log
/// says which rule refused whom (gRPC's own check would only close the socket).
std::shared_ptr<grpc::ServerCredentials> serverCredentials(const TlsOptions& tls);
/// How long one connection attempt (TCP connect and TLS handshake) may take.
constexpr int kConnectTimeoutMs = 20000;

/// A channel to `address` whose certificate must carry `expected_name` (kServerName or
/// robotName(id)), with our message limits.
std::shared_ptr<grpc::Channel> makeChannel(const std::string& address, const TlsOptions& tls,
                                           const std::string& expected_name);

class CertificateChecker;

/// Who calls a service, by the certificate its TLS handshake presented, checked against the
/// deployment CA (every call of a server goes through it before anything else).
class CallerCheck {
 public:
  explicit CallerCheck(const TlsOptions& tls);  ///< insecure: callers are trusted
  ~CallerCheck();

  struct Caller {
    int robot = -1;       ///< robot id of a checked certificate, 0 the server; -1 otherwise
    std::string refusal;  ///< why the caller is refused ("" when admitted or insecure)
  };
  Caller identify(const grpc::ServerContext& context) const;

 private:
  std::unique_ptr<CertificateChecker> checker_;  ///< null when insecure
};

/// Peer address and the name its certificate claims (not yet checked), for log lines.
std::string describeCaller(const grpc::ServerContext& context);

/// Where a client's channel goes and with what files: when a call finds it unreachable, a TLS
/// handshake of our own tells a misconfiguration from an outage (probeTls).
struct FarEnd {
  std::string address;
  TlsOptions tls;
  std::string expected_name;  ///< kServerName or robotName(id)
};

}  // namespace mapfuse::net
