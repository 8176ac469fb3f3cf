#pragma once
// Retries for gRPC calls (docs/distributed.md "Deadlines and retries"): an unreachable far end
// (UNAVAILABLE: not started yet, restarting, connection refused) is retried with capped
// exponential backoff for a total wait (RetryPolicy::unreachable_wait_s, minutes by default: a
// server that is restarted after a crash must find its agents still there); other transient
// failures (a deadline, a stream cut by a crash) for max_attempts; refusals (bad certificate,
// wrong robot, malformed data) fail at once; a refused certificate is a ConfigError. An
// unreachable far end is also checked for a TLS misconfiguration (probeTls), which gRPC reports
// as UNAVAILABLE like an outage: that is a ConfigError too, never retried.
#include <algorithm>
#include <chrono>
#include <sstream>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "credentials_grpc.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "tls_check.hpp"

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

inline std::string describeStatus(const grpc::Status& s) {
  return s.error_message() + " (gRPC code " + std::to_string(static_cast<int>(s.error_code())) +
         ")";
}

/// Throws the typed error of a final (not retried) failure.
[[noreturn]] inline void throwStatus(const std::string& what, const grpc::Status& s) {
  const std::string msg = what + ": " + describeStatus(s);
  if (retryable(s)) throw UnavailableError(msg);
  // The far end refused our certificate, or a robot's certificate used for another robot's id:
  // a configuration error, with the far end's reason.
  if (s.error_code() == grpc::StatusCode::UNAUTHENTICATED ||
      s.error_code() == grpc::StatusCode::PERMISSION_DENIED)
    throw ConfigError(what + ": refused: " + s.error_message());
  throw InputError(msg);
}

/// The retry state of one operation (a call, or a whole upload that spans several calls):
/// counts failures since the last progress and sleeps between attempts.
class Backoff {
 public:
  using Clock = std::chrono::steady_clock;

  /// `far_end` (optional, must outlive this): where the calls go, for the TLS diagnosis.
  Backoff(const RetryPolicy& policy, std::string what, const FarEnd* far_end = nullptr)
      : policy_(policy),
        what_(std::move(what)),
        far_end_(far_end),
        backoff_s_(policy.initial_backoff_s) {}

  /// The operation made progress (a call succeeded, a chunk was acknowledged): the failures
  /// before it no longer count.
  void reset() {
    failures_ = 0;
    other_failures_ = 0;
    backoff_s_ = policy_.initial_backoff_s;
  }

  /// After a failed attempt: sleeps and returns true when it should be tried again, returns
  /// false when to give up (then fail() throws the error).
  bool retryAfter(const grpc::Status& s) {
    if (s.ok() || !retryable(s)) return false;
    const Clock::time_point now = Clock::now();
    if (failures_++ == 0) first_failure_ = now;
    const double waited_s = std::chrono::duration<double>(now - first_failure_).count();
    double sleep_s = backoff_s_;
    if (s.error_code() == grpc::StatusCode::UNAVAILABLE) {
      diagnose(s);  // throws ConfigError for a far end that can never accept us
      const double left_s = policy_.unreachable_wait_s - waited_s;
      if (left_s <= 0) return false;
      sleep_s = std::min(sleep_s, left_s);
      if (left_s > 1e6)  // retried for as long as it takes (a live log while the robot runs)
        logger().warn("{}: unreachable ({}); retry {} in {:.1f} s", what_, s.error_message(),
                      failures_, sleep_s);
      else
        logger().warn("{}: unreachable ({}); retry {} in {:.1f} s (giving up in {:.0f} s)", what_,
                      s.error_message(), failures_, sleep_s, left_s);
    } else {
      if (++other_failures_ >= policy_.max_attempts) return false;
      logger().info("{}: {} (attempt {}/{}), retrying in {:.1f} s", what_, describeStatus(s),
                    other_failures_, policy_.max_attempts, sleep_s);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<long long>(sleep_s * 1e3)));
    backoff_s_ = std::min(policy_.max_backoff_s, backoff_s_ * policy_.multiplier);
    return true;
  }

  /// An unreachable far end may be one that refuses our TLS set-up, or whose certificate we
  /// refuse: gRPC reports both as UNAVAILABLE. A handshake of our own at the first such failure,
  /// then at most every 10 s, tells them apart; a misconfiguration throws ConfigError.
  void diagnose(const grpc::Status& s) {
    if (far_end_ == nullptr || far_end_->tls.insecure) return;
    const Clock::time_point now = Clock::now();
    if (probed_ && now - last_probe_ < std::chrono::seconds(10)) return;
    probed_ = true;
    last_probe_ = now;
    const std::string why = probeTls(far_end_->address, far_end_->tls, far_end_->expected_name);
    if (why.empty()) return;
    logger().debug("{}: gRPC said: {}", what_, describeStatus(s));
    throw ConfigError(what_ + ": " + why);
  }

  /// Throws the error for `s` after retryAfter() gave up (or for a refusal).
  [[noreturn]] void fail(const grpc::Status& s) const {
    if (s.error_code() == grpc::StatusCode::UNAVAILABLE && failures_ > 0) {
      const double waited_s = std::chrono::duration<double>(Clock::now() - first_failure_).count();
      std::ostringstream msg;
      msg.precision(3);
      msg << what_ << ": still unreachable after " << failures_ << " attempts over " << waited_s
          << " s (the retry limit is " << policy_.unreachable_wait_s
          << " s): " << describeStatus(s);
      throw UnavailableError(msg.str());
    }
    if (retryable(s) && other_failures_ > 0)
      throw UnavailableError(what_ + ": failed " + std::to_string(other_failures_) +
                             " times: " + describeStatus(s));
    throwStatus(what_, s);
  }

  /// Runs `call` (returning grpc::Status) until it succeeds or retryAfter() gives up; returns
  /// the last status.
  template <class Call>
  grpc::Status run(Call&& call) {
    for (;;) {
      const grpc::Status status = call();
      if (status.ok()) {
        reset();
        return status;
      }
      if (!retryAfter(status)) return status;
    }
  }

 private:
  const RetryPolicy& policy_;
  std::string what_;
  const FarEnd* far_end_;
  double backoff_s_;
  bool probed_ = false;
  Clock::time_point last_probe_{};
  int failures_ = 0;        ///< since the last progress, of any kind
  int other_failures_ = 0;  ///< of them, those that were not "unreachable"
  Clock::time_point first_failure_{};
};

/// One call with retries; throws (Backoff::fail) when it fails for good.
template <class Call>
void callWithRetries(const RetryPolicy& policy, const std::string& what, Call&& call,
                     const FarEnd* far_end = nullptr) {
  Backoff backoff(policy, what, far_end);
  const grpc::Status status = backoff.run(call);
  if (!status.ok()) backoff.fail(status);
}

}  // namespace mapfuse::net
