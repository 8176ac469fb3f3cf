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
#include <optional>
#include <string>
#include <vector>

#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/chunks.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/log_sender.hpp"

namespace mapfuse::net {

/// Deadlines and retries of the calls to one kind of far end (docs/distributed.md "Deadlines and
/// retries"): the server and the peer robots each have their own, because "unreachable" means
/// different things. A server that is unreachable is restarting after a crash and the whole
/// deployment waits for it; a peer that is unreachable may have finished and exited, and its
/// requester must go on without it (the link exchange counts the request as a failed link).
struct RetryPolicy {
  /// An unreachable far end (UNAVAILABLE: not started yet, restarting after a crash, connection
  /// refused, a TLS handshake cut) is retried for this long in total since the last progress.
  double unreachable_wait_s = 300.0;
  int max_attempts = 10;           ///< per call, including the first, for other transient failures
  double initial_backoff_s = 0.2;  ///< wait after the first failure ...
  double multiplier = 2.0;         ///< ... growing by this factor ...
  double max_backoff_s = 5.0;      ///< ... up to this
  double call_deadline_s = 30.0;   ///< one call (status, one chunk's acknowledgement)

  /// The server (agent --server-wait-s): waited for minutes, calls answered within seconds.
  static RetryPolicy server() { return {}; }
  /// A peer robot (agent --peer-wait-s): waited for long enough for a crashed agent to be
  /// restarted, not for one that has exited; a call may take as long as the peer's run, since
  /// the peer answers once it has reached the requester's time.
  static RetryPolicy peer() {
    RetryPolicy p;
    p.unreachable_wait_s = 60.0;
    p.call_deadline_s = 900.0;
    return p;
  }
};

struct GrpcTransportOptions {
  int robot = 1;                     ///< this robot (its certificate must say so)
  std::string server_address;        ///< MapServer ("" = uploads refused)
  std::string listen_address;        ///< own RobotPeer service ("" = none; ":0" picks a port)
  std::map<int, std::string> peers;  ///< robot id → RobotPeer address
  TlsOptions tls;
  RetryPolicy server_retry = RetryPolicy::server();  ///< uploads, status
  /// Keyframe and summary requests. A peer that stayed unreachable for its whole wait is taken
  /// as gone: later requests to it are tried once, without waiting, until one is answered.
  RetryPolicy peer_retry = RetryPolicy::peer();
  std::filesystem::path state_dir;  ///< outbox for unsent uploads ("" = none)
  int upload_window = 8;            ///< chunks in flight before waiting for acknowledgements
  /// Stream the robot's log while it runs (the pipeline's fusion.mode: live) instead of
  /// uploading at the end; falls back to the upload when the server does not fuse live.
  bool live = false;
  LiveUploadOptions live_upload;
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
  /// address cannot be bound. Called again, it swaps the provider; nullptr (the provider is
  /// going away) waits for the calls in progress, and peers then get UNAVAILABLE.
  void registerRobot(int robot, fusion::KeyframeProvider* provider) override;
  /// Starts the RobotPeer service before the robot exists (an agent, before it asks the server
  /// what it holds, which may wait minutes for a server that is down): peers' calls are then held
  /// until registerRobot() gives the provider, instead of finding this robot unreachable and
  /// taking it as gone. Throws IoError when the address cannot be bound.
  void startPeerService();
  /// Live: while the peer is unreachable, each retry also asks the server for its copy of the
  /// peer's keyframes, which it answers only when it holds them past `r.up_to_time_s` (the
  /// peer's own answer then); counted as "keyframes_from_server".
  std::vector<codec::EncodedKeyframe> requestKeyframes(const fusion::KeyframeRequest& r) override;
  std::vector<fusion::KeyframeSummary> requestSummaries(const fusion::SummaryRequest& r) override;
  /// Saves the upload to the outbox (with a state dir), then sends what the server lacks.
  /// Throws UnavailableError when the server stays unreachable, InputError when it refuses.
  /// Live: waits until the server has acknowledged the whole log instead (the end included).
  void upload(const fusion::RobotUpload& upload) override;
  /// Live: one entry of the robot's log, to the outbox and on to the server (never waits).
  void stream(const fusion::StreamEntry& entry) override;
  /// Live (options.live): asks the server what it holds of this robot's log and starts
  /// streaming. Returns true when the server holds the whole log already (a previous run of
  /// this agent finished it; the robot then runs again only to answer its peers, see
  /// keepUpload). Without a live server the robot uploads at the end (returns false).
  bool startLive();
  /// Whether the robot's log streams to a live server (after startLive()).
  bool streaming() const;
  /// Live: what the stream did (null before startLive()).
  std::optional<LiveUploadReport> liveReport() const;
  fusion::TrafficStats traffic() const override;

  /// Sends uploads a previous process left in the outbox. Returns how many.
  std::size_t flushOutbox();
  /// For a restarted agent: whether a previous process with the same state folder finished this
  /// robot's upload. An upload its outbox holds complete is sent now (only what the server
  /// lacks); one it has sent is checked with the server (GetUploadStatus). Returns the id of the
  /// upload the server now holds complete, "" when there is none (the robot has to run).
  std::string resumePreviousUpload();
  /// The server holds upload `upload_id` of this robot complete and the robot runs again only to
  /// answer its peers: its own requests fail at once (UnavailableError), and a later upload() is
  /// not sent: with the same id the server has it, with another the server keeps the first. It
  /// does not contact the server, which may have fused and exited meanwhile.
  void keepUpload(const std::string& upload_id);
  /// Sends prepared chunks (splitUpload) and waits for every acknowledgement.
  UploadReport sendChunks(const std::vector<Chunk>& chunks);
  const UploadReport& lastUpload() const { return last_upload_; }
  /// Robots whose upload the server holds completely (one Status call, with retries; an
  /// unreachable server is retried for `unreachable_wait_s`, < 0: server_retry's).
  /// A server that said it is finishing (serve --exit-after-fuse) is tried once, not waited for.
  std::vector<int> robotsDone(double unreachable_wait_s = -1.0);
  /// Whether a status reply said the server has done its final fusion and exits.
  bool serverFinishing() const;
  /// After this robot's upload: waits until the server holds a complete upload of every peer
  /// (then nobody will ask this robot for keyframes any more) or says it has finished, at most
  /// `linger_s`. A server that said it was finishing and is then unreachable has exited on
  /// purpose: it is not waited for. Returns false when the linger ran out.
  bool waitForPeers(const std::vector<int>& peers, double linger_s);
  /// One TLS handshake with the server, if it listens: throws ConfigError when its certificate
  /// or its answer shows that this robot's files can never work with it (not signed by --tls-ca,
  /// expired, another party's, this certificate refused). For an agent's start, so that a
  /// misconfiguration is reported before the robot's run, not after it.
  void checkServerTls() const;
  /// Port of the RobotPeer service (after registerRobot), 0 without one.
  int peerPort() const;
  /// Stops the RobotPeer service (also done by the destructor).
  void shutdown();

 private:
  struct Impl;
  void refuseWhenOnlyAnswering(int target) const;
  void startService(fusion::KeyframeProvider* provider);
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<LogSender> log_;
  UploadReport last_upload_;
  std::string kept_upload_;
};

}  // namespace mapfuse::net
