#pragma once
// fusion::Transport over gRPC (DESIGN §6): one robot's side. Requests to peers go to their
// RobotPeer services by address; the upload goes to the MapServer as a resumable stream of
// chunks, each acknowledged only after the server stored it. registerRobot() starts this robot's
// own RobotPeer service, which answers from its KeyframeProvider. Every call has a deadline and is
// retried with exponential backoff while the far end is unavailable.
#include <cstddef>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/chunks.hpp"
#include "mapfuse/net/credentials.hpp"

namespace mapfuse::net {

/// Retries of every call (docs/distributed.md "Deadlines and retries").
struct RetryPolicy {
  /// An unreachable far end (UNAVAILABLE: not started yet, restarting after a crash, connection
  /// refused) is retried for this long in total since the last progress (agent --server-wait-s).
  double unreachable_wait_s = 300.0;
  int max_attempts = 10;           ///< per call, including the first, for other transient failures
  double initial_backoff_s = 0.2;  ///< wait after the first failure ...
  double multiplier = 2.0;         ///< ... growing by this factor ...
  double max_backoff_s = 5.0;      ///< ... up to this
  double call_deadline_s = 30.0;   ///< status, one chunk's acknowledgement
  /// Keyframe/summary requests: the peer answers once it has reached the requester's time, which
  /// may take as long as its run.
  double peer_deadline_s = 900.0;
};

struct GrpcTransportOptions {
  int robot = 1;                     ///< this robot (its certificate must say so)
  std::string server_address;        ///< MapServer ("" = uploads refused)
  std::string listen_address;        ///< own RobotPeer service ("" = none; ":0" picks a port)
  std::map<int, std::string> peers;  ///< robot id → RobotPeer address
  TlsOptions tls;
  RetryPolicy retry;
  std::filesystem::path state_dir;  ///< outbox for unsent uploads ("" = none)
  int upload_window = 8;            ///< chunks in flight before waiting for acknowledgements
};

/// What the last upload did.
struct UploadReport {
  std::string upload_id;
  std::size_t chunks = 0;              ///< in the upload
  std::size_t chunks_sent = 0;         ///< sent in this process (the rest the server had)
  std::size_t attempts = 0;            ///< streams opened
  std::vector<double> ack_latency_ms;  ///< per sent chunk: write → acknowledgement
};

/// "2=host:port" items (the agent's --peers) → {2: "host:port"}. Throws ConfigError.
std::map<int, std::string> parsePeers(const std::vector<std::string>& items);

class GrpcTransport : public fusion::Transport {
 public:
  explicit GrpcTransport(GrpcTransportOptions options);
  ~GrpcTransport() override;
  GrpcTransport(const GrpcTransport&) = delete;
  GrpcTransport& operator=(const GrpcTransport&) = delete;

  /// Starts the RobotPeer service for `robot` (must be options.robot). Throws IoError when the
  /// address cannot be bound.
  void registerRobot(int robot, fusion::KeyframeProvider* provider) override;
  std::vector<io::EncodedKeyframe> requestKeyframes(const fusion::KeyframeRequest& r) override;
  std::vector<fusion::KeyframeSummary> requestSummaries(const fusion::SummaryRequest& r) override;
  /// Saves the upload to the outbox (with a state dir), then sends what the server lacks.
  /// Throws UnavailableError when the server stays unreachable, InputError when it refuses.
  void upload(const fusion::RobotUpload& upload) override;
  fusion::TrafficStats traffic() const override;

  /// Sends uploads a previous process left in the outbox. Returns how many.
  std::size_t flushOutbox();
  /// Sends prepared chunks (splitUpload) and waits for every acknowledgement.
  UploadReport sendChunks(const std::vector<Chunk>& chunks);
  const UploadReport& lastUpload() const { return last_upload_; }
  /// Robots whose upload the server holds completely (one Status call, with retries; an
  /// unreachable server is retried for `unreachable_wait_s`, < 0: the policy's).
  std::vector<int> robotsDone(double unreachable_wait_s = -1.0);
  /// Port of the RobotPeer service (after registerRobot), 0 without one.
  int peerPort() const;
  /// Stops the RobotPeer service (also done by the destructor).
  void shutdown();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  UploadReport last_upload_;
};

}  // namespace mapfuse::net
