#pragma once
// gRPC credentials from TlsOptions, and the caller's identity on the server side.
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "mapfuse/net/chunks.hpp"
#include "mapfuse/net/credentials.hpp"

namespace mapfuse::net {

/// Requires and verifies a client certificate signed by the CA (or insecure).
std::shared_ptr<grpc::ServerCredentials> serverCredentials(const TlsOptions& tls);
/// How long one connection attempt (TCP connect and TLS handshake) may take.
constexpr int kConnectTimeoutMs = 20000;

/// A channel to `address` whose certificate must carry `expected_name` (kServerName or
/// robotName(id)), with our message limits.
std::shared_ptr<grpc::Channel> makeChannel(const std::string& address, const TlsOptions& tls,
                                           const std::string& expected_name);

/// Robot id of the caller's verified certificate; -1 without one (insecure mode: the caller is
/// trusted, -1 too). 0 is the server.
int callerRobot(const grpc::ServerContext& context);
/// Peer address and identity for log lines.
std::string describeCaller(const grpc::ServerContext& context);

}  // namespace mapfuse::net
