#pragma once
// Exponential backoff for gRPC calls: retry while the far end is unavailable (not started yet,
// restarting), give up at once on refusals (bad certificate, wrong robot, malformed data).
#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/net/grpc_transport.hpp"

namespace mapfuse::net {

inline bool retryable(const grpc::Status& s) {
  switch (s.error_code()) {
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED:
    case grpc::StatusCode::ABORTED:
    case grpc::StatusCode::INTERNAL:  // e.g. a stream cut by a server crash
    case grpc::StatusCode::UNKNOWN:
      return true;
    default:
      return false;
  }
}

inline std::chrono::system_clock::time_point deadlineIn(double seconds) {
  return std::chrono::system_clock::now() +
         std::chrono::milliseconds(static_cast<long long>(seconds * 1000.0));
}

/// Throws the typed error of a final (not retried) failure.
[[noreturn]] inline void throwStatus(const std::string& what, const grpc::Status& s) {
  const std::string msg = what + ": " + s.error_message() + " (gRPC code " +
                          std::to_string(static_cast<int>(s.error_code())) + ")";
  if (retryable(s)) throw UnavailableError(msg);
  throw InputError(msg);
}

/// Runs `call` (returning grpc::Status) until it succeeds, fails for good, or runs out of
/// attempts; sleeps with exponential backoff between attempts.
template <class Call>
grpc::Status withRetries(const RetryPolicy& policy, const std::string& what, Call&& call) {
  double backoff = policy.initial_backoff_s;
  grpc::Status status;
  for (int attempt = 1;; ++attempt) {
    status = call();
    if (status.ok() || !retryable(status) || attempt >= policy.max_attempts) return status;
    logger().debug("{}: {} (attempt {}/{}), retrying in {:.1f} s", what, status.error_message(),
                   attempt, policy.max_attempts, backoff);
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<long long>(backoff * 1e3)));
    backoff = std::min(policy.max_backoff_s, backoff * policy.multiplier);
  }
}

}  // namespace mapfuse::net
