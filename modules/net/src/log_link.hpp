#pragma once
// What a LogSender needs of the gRPC side (grpc_transport.cpp builds it).
#include <cstddef>
#include <functional>

#include "credentials_grpc.hpp"
#include "mapfuse.grpc.pb.h"
#include "mapfuse/net/grpc_transport.hpp"

namespace mapfuse::net::detail {

struct LogSenderLink {
  pb::MapServer::Stub* stub = nullptr;
  RetryPolicy policy;  ///< the server's
  FarEnd far_end;
  std::function<void(std::size_t)> count;  ///< bytes written to the server
};

}  // namespace mapfuse::net::detail
