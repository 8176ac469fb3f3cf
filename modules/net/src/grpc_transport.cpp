#include "mapfuse/net/grpc_transport.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <set>
#include <shared_mutex>
#include <thread>

#include "convert.hpp"
#include "credentials_grpc.hpp"
#include "log_link.hpp"
#include "mapfuse.grpc.pb.h"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/net/outbox.hpp"
#include "retry.hpp"

namespace mapfuse::net {
namespace {

/// RobotPeer: answers this robot's peers from its KeyframeProvider.
class PeerService final : public pb::RobotPeer::Service {
 public:
  PeerService(int robot, fusion::KeyframeProvider* provider, const TlsOptions& tls)
      : robot_(robot),
        provider_(provider),
        registered_(provider != nullptr),
        insecure_(tls.insecure),
        callers_(tls) {}

  grpc::Status RequestKeyframes(grpc::ServerContext* ctx, const pb::KeyframeRequest* in,
                                pb::KeyframeBatch* out) override {
    if (auto s = admit(*ctx, in->requester(), in->target(), "keyframes"); !s.ok()) return s;
    std::shared_lock<std::shared_mutex> lock(provider_mutex_);
    if (!awaitProvider(lock, *ctx)) return stopped();
    try {
      const auto keyframes = provider_->provideKeyframes(fromProto(*in));
      for (const auto& k : keyframes) toProto(k, out->add_keyframes());
    } catch (const Error& e) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, e.what());
    }
    return checkSize(*out, "keyframes");
  }

  grpc::Status RequestSummaries(grpc::ServerContext* ctx, const pb::SummaryRequest* in,
                                pb::SummaryBatch* out) override {
    if (auto s = admit(*ctx, in->requester(), in->target(), "summaries"); !s.ok()) return s;
    std::shared_lock<std::shared_mutex> lock(provider_mutex_);
    if (!awaitProvider(lock, *ctx)) return stopped();
    try {
      const auto summaries = provider_->provideSummaries(fromProto(*in));
      for (const auto& k : summaries) toProto(k, out->add_summaries());
    } catch (const Error& e) {
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, e.what());
    }
    return checkSize(*out, "summaries");
  }

  /// Another provider, or none (nullptr: the robot's run object is going away). Waits for the
  /// calls in progress: once it returns, no call uses the previous provider.
  void setProvider(fusion::KeyframeProvider* provider) {
    const std::unique_lock<std::shared_mutex> lock(provider_mutex_);
    provider_ = provider;
    registered_ = registered_ || provider != nullptr;
    provider_cv_.notify_all();
  }

 private:
  /// A service started before its robot (GrpcTransport::startPeerService) holds a call until
  /// the robot is there, as a robot holds one until it reaches the requester's time; false when
  /// there is no provider (any more) to answer it.
  bool awaitProvider(std::shared_lock<std::shared_mutex>& lock, const grpc::ServerContext& ctx) {
    while (provider_ == nullptr && !registered_ && !ctx.IsCancelled())
      provider_cv_.wait_for(lock, std::chrono::milliseconds(200));
    return provider_ != nullptr;
  }

  grpc::Status stopped() const {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        "robot " + std::to_string(robot_) + " no longer answers: its run is over");
  }

  grpc::Status admit(const grpc::ServerContext& ctx, int requester, int target,
                     const char* what) const {
    if (!insecure_) {
      const CallerCheck::Caller c = callers_.identify(ctx);
      const int caller = c.robot;
      if (!c.refusal.empty() || caller <= 0) {
        const std::string why = c.refusal.empty() ? "not a robot certificate" : c.refusal;
        logger().warn("robot {}: refused a {} request from {}: {}", robot_, what,
                      describeCaller(ctx), why);
        return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                            "robot " + std::to_string(robot_) +
                                " requires a robot certificate of this deployment: " + why);
      }
      if (caller != requester) {
        logger().warn(
            "robot {}: refused a {} request from {}: its certificate is robot {}, the "
            "request says robot {}",
            robot_, what, describeCaller(ctx), caller, requester);
        return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                            "certificate of robot " + std::to_string(caller) +
                                " cannot ask as robot " + std::to_string(requester));
      }
    }
    if (target != robot_)
      return grpc::Status(grpc::StatusCode::NOT_FOUND, "this is robot " + std::to_string(robot_) +
                                                           ", not robot " + std::to_string(target));
    return grpc::Status::OK;
  }

  grpc::Status checkSize(const google::protobuf::Message& reply, const char* what) const {
    const std::size_t bytes = reply.ByteSizeLong();
    if (bytes <= kMaxChunkBytes) return grpc::Status::OK;
    logger().warn("robot {}: {} reply of {} bytes exceeds the message limit of {}", robot_, what,
                  bytes, kMaxChunkBytes);
    return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        std::string(what) + " reply of " + std::to_string(bytes) +
                            " bytes exceeds the limit of " + std::to_string(kMaxChunkBytes));
  }

  int robot_;
  /// Held shared by every call using provider_, exclusively to change it.
  std::shared_mutex provider_mutex_;
  std::condition_variable_any provider_cv_;  ///< a provider was set
  fusion::KeyframeProvider* provider_;
  bool registered_;  ///< a provider was set once (after it goes away, calls are refused)
  bool insecure_;
  CallerCheck callers_;
};

}  // namespace

std::map<int, std::string> parsePeers(const std::vector<std::string>& items) {
  std::map<int, std::string> peers;
  for (const auto& item : items) {
    const auto eq = item.find('=');
    int id = 0;
    try {
      id = eq == std::string::npos ? 0 : std::stoi(item.substr(0, eq));
    } catch (const std::exception&) {
      id = 0;
    }
    if (id <= 0 || eq + 1 >= item.size())
      throw ConfigError("--peers: '" + item + "' is not ID=HOST:PORT");
    peers[id] = item.substr(eq + 1);
  }
  return peers;
}

struct GrpcTransport::Impl {
  GrpcTransportOptions options;
  std::unique_ptr<PeerService> service;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  std::unique_ptr<Outbox> outbox;

  mutable std::mutex mutex;
  std::map<int, std::unique_ptr<pb::RobotPeer::Stub>> peers;
  std::unique_ptr<pb::MapServer::Stub> map_server;
  std::set<int> gone_peers;  ///< stayed unreachable for a whole peer wait
  /// The server said it has done its final fusion and exits (Status.finishing): once it is
  /// unreachable it is gone on purpose, not restarting, and is not waited for.
  std::atomic<bool> server_finishing{false};
  fusion::TrafficStats traffic;

  void count(int robot, const std::string& kind, std::size_t bytes) {
    std::lock_guard<std::mutex> lock(mutex);
    auto& c = traffic.by_robot[robot][kind];
    ++c.messages;
    c.bytes += bytes;
  }

  pb::RobotPeer::Stub& peer(int robot) {
    std::lock_guard<std::mutex> lock(mutex);
    auto& stub = peers[robot];
    if (!stub) {
      const auto it = options.peers.find(robot);
      if (it == options.peers.end())
        throw UnavailableError("robot " + std::to_string(robot) +
                               " has no address (give it with --peers ID=ADDR)");
      stub = pb::RobotPeer::NewStub(makeChannel(it->second, options.tls, robotName(robot)));
    }
    return *stub;
  }

  /// A request to robot `robot` with the peer policy. A peer that stayed unreachable for its
  /// whole wait is taken as gone (it may have finished and exited): the next requests to it are
  /// tried once, without waiting, until one is answered; otherwise a requester would wait the
  /// whole time again for every keyframe it makes.
  template <class Call>
  void callPeer(int robot, const std::string& what, Call&& call) {
    RetryPolicy policy = options.peer_retry;
    bool gone = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      gone = gone_peers.count(robot) > 0;
    }
    if (gone) policy.unreachable_wait_s = 0.0;
    const FarEnd far_end = peerEnd(robot);
    Backoff backoff(policy, what, &far_end);
    const grpc::Status status = backoff.run(call);
    const bool unreachable = status.error_code() == grpc::StatusCode::UNAVAILABLE;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (status.ok())
        gone_peers.erase(robot);
      else if (unreachable)
        gone_peers.insert(robot);
    }
    if (status.ok()) return;
    if (gone && unreachable)
      throw UnavailableError(
          what + ": still unreachable (" + status.error_message() +
          "); it stayed unreachable for the whole wait of " +
          std::to_string(static_cast<int>(options.peer_retry.unreachable_wait_s)) +
          " s before, so it was asked once");
    if (unreachable && !gone)
      logger().warn("{}: taken as gone; later requests to robot {} are tried once", what, robot);
    backoff.fail(status);
  }

  /// The server's copy of a peer's keyframes (MapServer.PeerKeyframes), one attempt: whether it
  /// answered. Live only (a batch server holds no keyframes while the robots run).
  bool keyframesFromServer(const pb::KeyframeRequest& request, pb::KeyframeBatch* reply) {
    if (options.server_address.empty() || !options.live) return false;
    grpc::ClientContext ctx;
    ctx.set_deadline(deadlineIn(std::min(10.0, options.server_retry.call_deadline_s)));
    reply->Clear();
    const grpc::Status s = mapServer().PeerKeyframes(&ctx, request, reply);
    if (s.ok()) return true;
    logger().debug("keyframes of robot {} from the server: {}", request.target(),
                   describeStatus(s));
    reply->Clear();
    return false;
  }

  FarEnd serverEnd() const { return {options.server_address, options.tls, kServerName}; }
  FarEnd peerEnd(int robot) const {
    const auto it = options.peers.find(robot);
    return {it == options.peers.end() ? std::string() : it->second, options.tls, robotName(robot)};
  }

  pb::MapServer::Stub& mapServer() {
    std::lock_guard<std::mutex> lock(mutex);
    if (!map_server) {
      if (options.server_address.empty()) throw UnavailableError("no server address (--server)");
      map_server =
          pb::MapServer::NewStub(makeChannel(options.server_address, options.tls, kServerName));
    }
    return *map_server;
  }

  /// An upload's first step: the chunks the server does not hold yet (GetUploadStatus, retried
  /// with the upload's backoff).
  std::vector<const Chunk*> missingChunks(const std::vector<Chunk>& chunks, int robot,
                                          const std::string& upload_id, Backoff& backoff) {
    auto& stub = mapServer();
    pb::UploadStatusRequest sreq;
    sreq.set_robot(robot);
    sreq.set_upload_id(upload_id);
    pb::UploadStatusReply sreply;
    grpc::Status status;
    do {
      grpc::ClientContext ctx;
      ctx.set_deadline(deadlineIn(options.server_retry.call_deadline_s));
      sreply.Clear();
      status = stub.GetUploadStatus(&ctx, sreq, &sreply);
    } while (!status.ok() && backoff.retryAfter(status));
    if (!status.ok()) backoff.fail(status);
    const std::set<std::uint32_t> stored(sreply.stored_seqs().begin(), sreply.stored_seqs().end());
    std::vector<const Chunk*> missing;
    for (const auto& c : chunks)
      if (!stored.count(c.seq)) missing.push_back(&c);
    return missing;
  }

  /// What one upload stream did.
  struct UploadRound {
    std::size_t acknowledged = 0;
    std::string refusal;  ///< a chunk the server refused (not retried)
    grpc::Status status;  ///< the stream's end
  };

  /// An upload's second step: one stream of the missing chunks, at most upload_window of them
  /// unacknowledged; each acknowledgement means "stored durably".
  UploadRound streamChunks(const std::vector<const Chunk*>& missing, int robot, Backoff& backoff,
                           UploadReport& report) {
    grpc::ClientContext ctx;
    ctx.set_deadline(deadlineIn(options.server_retry.call_deadline_s +
                                1.0 * static_cast<double>(missing.size())));
    auto stream = mapServer().Upload(&ctx);
    std::deque<std::pair<std::uint32_t, std::chrono::steady_clock::time_point>> in_flight;
    const std::size_t window = static_cast<std::size_t>(std::max(1, options.upload_window));
    std::size_t next = 0;
    bool broken = false;
    UploadRound round;
    while ((next < missing.size() || !in_flight.empty()) && !broken) {
      while (next < missing.size() && in_flight.size() < window) {
        const Chunk& c = *missing[next++];
        pb::UploadChunk m;
        toProto(c, &m);
        m.set_crc32(crc32(c.payload));
        in_flight.emplace_back(c.seq, std::chrono::steady_clock::now());
        if (!stream->Write(m)) {
          broken = true;
          break;
        }
        count(robot, "upload", m.ByteSizeLong());
        ++report.chunks_sent;
      }
      if (broken) break;
      pb::ChunkAck ack;
      if (!stream->Read(&ack)) {
        broken = true;
        break;
      }
      if (!ack.stored()) {
        round.refusal = "chunk " + std::to_string(ack.seq()) + " refused: " + ack.error();
        broken = true;
        break;
      }
      ++round.acknowledged;
      backoff.reset();  // progress: an outage after this one gets the whole wait again
      if (!in_flight.empty() && in_flight.front().first == ack.seq()) {
        report.ack_latency_ms.push_back(msSince(in_flight.front().second));
        in_flight.pop_front();
      }
    }
    if (!broken) stream->WritesDone();
    round.status = stream->Finish();
    return round;
  }
};

GrpcTransport::GrpcTransport(GrpcTransportOptions options) : impl_(std::make_unique<Impl>()) {
  if (const std::string why = options.tls.validate(); !why.empty())
    throw ConfigError("transport of robot " + std::to_string(options.robot) + ": " + why);
  if (!options.tls.insecure) {
    const int id = robotIdOfCertificate(options.tls.cert_file);
    if (id != options.robot)
      throw ConfigError(options.tls.cert_file + " is the certificate of " +
                        (id > 0 ? "robot " + std::to_string(id) : std::string("no robot")) +
                        ", not of robot " + std::to_string(options.robot));
  }
  if (!options.state_dir.empty()) impl_->outbox = std::make_unique<Outbox>(options.state_dir);
  impl_->options = std::move(options);
}

GrpcTransport::~GrpcTransport() {
  log_.reset();
  shutdown();
}

bool GrpcTransport::startLive() {
  if (!impl_->options.live || log_) return false;
  auto link = std::make_unique<detail::LogSenderLink>();
  link->stub = &impl_->mapServer();
  link->policy = impl_->options.server_retry;
  link->far_end = impl_->serverEnd();
  const int robot = impl_->options.robot;
  link->count = [this, robot](std::size_t bytes) { impl_->count(robot, "stream", bytes); };
  log_ = std::make_unique<LogSender>(robot, impl_->options.state_dir, impl_->options.live_upload,
                                     std::move(link));
  return log_->start();
}

void GrpcTransport::stream(const fusion::StreamEntry& entry) {
  if (log_ && kept_upload_.empty()) log_->add(entry);
}

bool GrpcTransport::streaming() const {
  return log_ && log_->serverIsLive();
}

std::optional<LiveUploadReport> GrpcTransport::liveReport() const {
  if (!log_) return std::nullopt;
  return log_->report();
}

void GrpcTransport::shutdown() {
  if (impl_->server) {
    impl_->server->Shutdown(deadlineIn(2.0));
    impl_->server.reset();
  }
}

void GrpcTransport::checkServerTls() const {
  if (impl_->options.tls.insecure || impl_->options.server_address.empty()) return;
  const std::string why = probeTls(impl_->options.server_address, impl_->options.tls, kServerName);
  if (!why.empty()) throw ConfigError("robot " + std::to_string(impl_->options.robot) + ": " + why);
}

int GrpcTransport::peerPort() const {
  return impl_->port;
}

void GrpcTransport::registerRobot(int robot, fusion::KeyframeProvider* provider) {
  if (robot != impl_->options.robot)
    throw ConfigError("transport of robot " + std::to_string(impl_->options.robot) +
                      " cannot serve robot " + std::to_string(robot));
  if (impl_->service) {
    // The service keeps running (the port stays this robot's); a provider that goes away (its
    // destructor passes nullptr) is never called again: peers get UNAVAILABLE instead.
    impl_->service->setProvider(provider);
    return;
  }
  if (impl_->options.listen_address.empty() || provider == nullptr) return;
  startService(provider);
}

void GrpcTransport::startPeerService() {
  if (impl_->options.listen_address.empty() || impl_->service) return;
  startService(nullptr);
}

void GrpcTransport::startService(fusion::KeyframeProvider* provider) {
  const int robot = impl_->options.robot;
  impl_->service = std::make_unique<PeerService>(robot, provider, impl_->options.tls);
  grpc::ServerBuilder builder;
  builder.AddListeningPort(impl_->options.listen_address, serverCredentials(impl_->options.tls),
                           &impl_->port);
  builder.SetMaxReceiveMessageSize(kMaxGrpcMessageBytes);
  builder.SetMaxSendMessageSize(kMaxGrpcMessageBytes);
  builder.RegisterService(impl_->service.get());
  impl_->server = builder.BuildAndStart();
  if (!impl_->server || impl_->port == 0)
    throw IoError("robot " + std::to_string(robot) + ": cannot listen on " +
                  impl_->options.listen_address);
  logger().info("robot {}: peer service on port {}", robot, impl_->port);
}

std::vector<codec::EncodedKeyframe> GrpcTransport::requestKeyframes(
    const fusion::KeyframeRequest& r) {
  refuseWhenOnlyAnswering(r.target);
  auto& stub = impl_->peer(r.target);
  pb::KeyframeRequest request;
  toProto(r, &request);
  pb::KeyframeBatch reply;
  const std::string what = "keyframes from robot " + std::to_string(r.target);
  bool from_server = false;
  impl_->callPeer(r.target, what, [&] {
    grpc::ClientContext ctx;
    ctx.set_deadline(deadlineIn(impl_->options.peer_retry.call_deadline_s));
    reply.Clear();
    const grpc::Status s = stub.RequestKeyframes(&ctx, request, &reply);
    // The peer is unreachable: the server's copy of its log may hold the answer (#27).
    if (s.error_code() == grpc::StatusCode::UNAVAILABLE &&
        impl_->keyframesFromServer(request, &reply)) {
      from_server = true;
      return grpc::Status::OK;
    }
    return s;
  });
  impl_->count(r.requester, "requests", request.ByteSizeLong());
  impl_->count(r.target, from_server ? "keyframes_from_server" : "keyframes", reply.ByteSizeLong());
  if (from_server)
    logger().info(
        "{}: robot {} unreachable; answered from the server's copy of its log ({} "
        "keyframes)",
        what, r.target, reply.keyframes_size());
  std::vector<codec::EncodedKeyframe> out;
  for (const auto& k : reply.keyframes()) out.push_back(fromProto(k));
  return out;
}

std::vector<fusion::KeyframeSummary> GrpcTransport::requestSummaries(
    const fusion::SummaryRequest& r) {
  refuseWhenOnlyAnswering(r.target);
  auto& stub = impl_->peer(r.target);
  pb::SummaryRequest request;
  toProto(r, &request);
  pb::SummaryBatch reply;
  const std::string what = "summaries from robot " + std::to_string(r.target);
  impl_->callPeer(r.target, what, [&] {
    grpc::ClientContext ctx;
    ctx.set_deadline(deadlineIn(impl_->options.peer_retry.call_deadline_s));
    reply.Clear();
    return stub.RequestSummaries(&ctx, request, &reply);
  });
  impl_->count(r.requester, "requests", request.ByteSizeLong());
  impl_->count(r.target, "summaries", reply.ByteSizeLong());
  std::vector<fusion::KeyframeSummary> out;
  for (const auto& s : reply.summaries()) out.push_back(fromProto(s));
  return out;
}

void GrpcTransport::upload(const fusion::RobotUpload& upload) {
  if (log_ && log_->serverIsLive()) {
    // Live: the log carried everything (its end included); wait for its last acknowledgements.
    last_upload_ = UploadReport{};
    last_upload_.upload_id = "live";
    if (!kept_upload_.empty()) return;  // the server holds the whole log (a previous run)
    log_->drain(impl_->options.server_retry.unreachable_wait_s);
    const LiveUploadReport r = log_->report();
    last_upload_.chunks = r.entries;
    last_upload_.chunks_sent = r.acknowledged;
    last_upload_.attempts = r.streams;
    last_upload_.ack_latency_ms = r.ack_latency_ms;
    logger().info("robot {}: live log complete on the server ({} entries, {} sent now)",
                  impl_->options.robot, r.entries, r.acknowledged);
    return;
  }
  const auto chunks = splitUpload(upload);
  if (!kept_upload_.empty()) {
    // A run only to answer the peers sends nothing, also when it made the same upload again (the
    // usual case: its own requests were refused, but a robot that asked nothing makes the same
    // map). The server holds that upload complete already, and a server started with
    // --exit-after-fuse may have fused and exited meanwhile: sending would wait for it in vain
    // for the whole server wait (issue 9, the simulated distributed test).
    if (chunks.front().upload_id == kept_upload_)
      logger().info(
          "robot {}: this run's upload {} is the one the server holds complete from a previous "
          "run of this agent; nothing to send",
          impl_->options.robot, kept_upload_);
    else
      logger().warn(
          "robot {}: this run's upload {} differs from {}, which the server holds complete from "
          "a previous run of this agent; not sent (the server keeps the first)",
          impl_->options.robot, chunks.front().upload_id, kept_upload_);
    last_upload_ = UploadReport{};
    last_upload_.upload_id = kept_upload_;
    if (chunks.front().upload_id == kept_upload_) last_upload_.chunks = chunks.size();
    return;
  }
  if (impl_->outbox) impl_->outbox->save(chunks);
  last_upload_ = sendChunks(chunks);
  if (impl_->outbox) impl_->outbox->markSent(chunks.front().upload_id);
}

std::size_t GrpcTransport::flushOutbox() {
  if (!impl_->outbox) return 0;
  std::size_t n = 0;
  for (const auto& chunks : impl_->outbox->pending()) {
    if (chunks.empty() || chunks.front().robot != impl_->options.robot) continue;
    logger().info("robot {}: resuming upload {} from the state directory", impl_->options.robot,
                  chunks.front().upload_id);
    last_upload_ = sendChunks(chunks);
    impl_->outbox->markSent(chunks.front().upload_id);
    ++n;
  }
  return n;
}

std::string GrpcTransport::resumePreviousUpload() {
  if (!impl_->outbox) return "";
  const int robot = impl_->options.robot;
  if (flushOutbox() > 0) return last_upload_.upload_id;
  const auto sent = impl_->outbox->sent();
  if (sent.empty()) return "";
  auto& stub = impl_->mapServer();
  const FarEnd far_end = impl_->serverEnd();
  for (const auto& id : sent) {
    pb::UploadStatusRequest request;
    request.set_robot(robot);
    request.set_upload_id(id);
    pb::UploadStatusReply reply;
    callWithRetries(
        impl_->options.server_retry,
        "status of upload " + id + " at the server at " + impl_->options.server_address,
        [&] {
          grpc::ClientContext ctx;
          ctx.set_deadline(deadlineIn(impl_->options.server_retry.call_deadline_s));
          reply.Clear();
          return stub.GetUploadStatus(&ctx, request, &reply);
        },
        &far_end);
    if (reply.complete()) {
      logger().info(
          "robot {}: upload {} (sent by a previous run of this agent) is complete on "
          "the server ({} chunks)",
          robot, id, reply.total());
      last_upload_ = UploadReport{};
      last_upload_.upload_id = id;
      last_upload_.chunks = reply.total();
      return id;
    }
    logger().warn(
        "robot {}: upload {} was sent by a previous run but the server holds {} of its "
        "chunks (a new store?); running again",
        robot, id, reply.stored_seqs_size());
  }
  return "";
}

void GrpcTransport::keepUpload(const std::string& upload_id) {
  kept_upload_ = upload_id;
}

void GrpcTransport::refuseWhenOnlyAnswering(int target) const {
  // A robot answers from its own frames only (fusion/transport.hpp), so a run whose upload is
  // kept needs no answers of its peers: they could only change an upload that is not sent, and
  // a peer that has exited would cost it a wait.
  if (!kept_upload_.empty())
    throw UnavailableError(
        "robot " + std::to_string(impl_->options.robot) + " only answers its peers (its upload " +
        kept_upload_ + " is complete on the server): not asking robot " + std::to_string(target));
}

UploadReport GrpcTransport::sendChunks(const std::vector<Chunk>& chunks) {
  UploadReport report;
  if (chunks.empty()) return report;
  const int robot = chunks.front().robot;
  report.upload_id = chunks.front().upload_id;
  report.chunks = chunks.size();
  const RetryPolicy& policy = impl_->options.server_retry;
  const std::string what = "upload " + report.upload_id + " of robot " + std::to_string(robot) +
                           " to the server at " + impl_->options.server_address;

  // One retry state for the whole upload: the failures since the last acknowledged chunk count.
  const FarEnd far_end = impl_->serverEnd();
  Backoff backoff(policy, what, &far_end);
  int rounds_without_progress = 0;
  for (;;) {
    ++report.attempts;
    // 1. What does the server have already? (after a restart of either side)
    const std::vector<const Chunk*> missing =
        impl_->missingChunks(chunks, robot, report.upload_id, backoff);
    if (missing.empty()) {
      logger().info("robot {}: {} complete on the server ({} chunks, {} sent now)", robot,
                    report.upload_id, report.chunks, report.chunks_sent);
      return report;
    }
    // 2. Stream the missing chunks; each acknowledgement means "stored durably".
    const Impl::UploadRound round = impl_->streamChunks(missing, robot, backoff, report);
    if (!round.refusal.empty()) throw InputError(what + ": " + round.refusal);
    if (!round.status.ok()) {
      if (!backoff.retryAfter(round.status)) backoff.fail(round.status);
    } else if (round.acknowledged == 0 && ++rounds_without_progress >= policy.max_attempts) {
      throw UnavailableError(what + ": the server ends the stream without storing anything");
    }
    // Loop: the status call tells what is still missing (also after a clean finish).
  }
}

std::vector<int> GrpcTransport::robotsDone(double unreachable_wait_s) {
  auto& stub = impl_->mapServer();
  pb::StatusRequest request;
  pb::ServerStatus reply;
  RetryPolicy policy = impl_->options.server_retry;
  if (unreachable_wait_s >= 0) policy.unreachable_wait_s = unreachable_wait_s;
  if (impl_->server_finishing) policy.unreachable_wait_s = 0.0;  // gone on purpose: one attempt
  const FarEnd far_end = impl_->serverEnd();
  callWithRetries(
      policy, "server status",
      [&] {
        grpc::ClientContext ctx;
        ctx.set_deadline(deadlineIn(policy.call_deadline_s));
        reply.Clear();
        return stub.Status(&ctx, request, &reply);
      },
      &far_end);
  if (reply.finishing() && !impl_->server_finishing.exchange(true))
    logger().info("robot {}: the server has done its final fusion and is finishing",
                  impl_->options.robot);
  std::set<int> done;
  for (const auto& r : reply.robots())
    if (r.complete()) done.insert(r.robot());
  return {done.begin(), done.end()};
}

bool GrpcTransport::serverFinishing() const {
  return impl_->server_finishing;
}

bool GrpcTransport::waitForPeers(const std::vector<int>& peers, double linger_s) {
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<long long>(linger_s * 1e3));
  while (std::chrono::steady_clock::now() < until) {
    std::set<int> done;
    const double left_s =
        std::chrono::duration<double>(until - std::chrono::steady_clock::now()).count();
    try {
      for (const int r : robotsDone(std::max(0.0, left_s))) done.insert(r);
    } catch (const ConfigError&) {
      throw;
    } catch (const Error& e) {
      logger().debug("status: {}", e.what());
    }
    if (std::all_of(peers.begin(), peers.end(), [&](int p) { return done.count(p) > 0; }))
      return true;
    if (impl_->server_finishing) {
      // It fused without them (a Fuse call) or has exited after saying so: nobody will fuse
      // what a peer might still ask of this robot.
      logger().info("robot {}: the server has finished; leaving", impl_->options.robot);
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  logger().warn("robot {}: peers still running after {} s; leaving", impl_->options.robot,
                linger_s);
  return false;
}

fusion::TrafficStats GrpcTransport::traffic() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->traffic;
}

}  // namespace mapfuse::net
