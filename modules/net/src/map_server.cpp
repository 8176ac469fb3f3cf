#include "mapfuse/net/map_server.hpp"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <fstream>

#include "convert.hpp"
#include "credentials_grpc.hpp"
#include "mapfuse.grpc.pb.h"
#include "mapfuse/core/log.hpp"
#include "retry.hpp"

namespace mapfuse::net {

class GrpcServerHolder {
 public:
  std::unique_ptr<grpc::Server> server;
};

namespace {

/// The server's copy of robot `r.target()`'s keyframes, selected as the robot itself answers
/// (RobotRunner::provideKeyframes): the listed indices, or the `latest` newest, made before
/// `up_to_time_s`. Answered only when the keyframe lane held without a gap reaches past that
/// time (or the log has ended): then it holds every keyframe the robot had made before it, and
/// the answer is the robot's own. Returns why not otherwise.
std::string keyframesFromStore(const UploadStore& store, const pb::KeyframeRequest& r,
                               pb::KeyframeBatch* out) {
  const UploadStore::LogInfo log = store.logOf(r.target());
  std::map<std::uint64_t, pb::EncodedKeyframe> lane;  // by lane_seq
  for (const WireEntry& e : store.entries(r.target())) {
    if (e.kind != EntryKind::kKeyframe) continue;
    pb::EncodedKeyframe k;
    if (k.ParseFromString(e.payload)) lane.emplace(e.lane_seq, std::move(k));
  }
  std::vector<const pb::EncodedKeyframe*> held;  // lane_seq 0, 1, ... without a gap
  for (auto it = lane.begin(); it != lane.end() && it->first == held.size(); ++it)
    held.push_back(&it->second);
  const double t = r.up_to_time_s();
  const bool past = std::any_of(held.begin(), held.end(), [&](const pb::EncodedKeyframe* k) {
    return k->timestamp_s() >= t;
  });
  if (!log.ended && !past)
    return "the server holds " + std::to_string(held.size()) + " keyframes of robot " +
           std::to_string(r.target()) +
           (held.empty() ? std::string()
                         : " up to t = " + std::to_string(held.back()->timestamp_s()) + " s") +
           ", not every keyframe it made before t = " + std::to_string(t) + " s";
  if (r.indices_size() > 0) {
    for (const std::int64_t i : r.indices())
      for (const pb::EncodedKeyframe* k : held)
        if (k->index() == i && k->timestamp_s() < t) *out->add_keyframes() = *k;
    return {};
  }
  for (auto it = held.rbegin(); it != held.rend() && out->keyframes_size() < r.latest(); ++it)
    if ((*it)->timestamp_s() < t) *out->add_keyframes() = **it;  // newest first
  return {};
}

}  // namespace

class MapServer::Service final : public pb::MapServer::Service {
 public:
  explicit Service(MapServer& owner) : owner_(owner) {}

  grpc::Status GetUploadStatus(grpc::ServerContext* ctx, const pb::UploadStatusRequest* in,
                               pb::UploadStatusReply* out) override {
    if (auto s = admit(*ctx, in->robot(), "upload status"); !s.ok()) return s;
    const auto seqs = owner_.store_->storedSeqs(in->robot(), in->upload_id());
    for (const auto s : seqs) out->add_stored_seqs(s);
    for (const auto& u : owner_.store_->uploads())
      if (u.robot == in->robot() && u.upload_id == in->upload_id()) {
        out->set_total(u.total);
        out->set_complete(u.complete);
      }
    return grpc::Status::OK;
  }

  grpc::Status Upload(grpc::ServerContext* ctx,
                      grpc::ServerReaderWriter<pb::ChunkAck, pb::UploadChunk>* stream) override {
    pb::UploadChunk m;
    std::size_t received = 0, duplicates = 0;
    int robot = -1;
    std::string upload_id;
    std::uint32_t total = 0;
    while (stream->Read(&m)) {
      if (auto s = admit(*ctx, m.robot(), "upload"); !s.ok()) return s;
      robot = m.robot();
      upload_id = m.upload_id();
      total = m.total();
      Chunk c{m.robot(),
              m.upload_id(),
              m.seq(),
              m.total(),
              static_cast<ChunkKind>(m.kind()),
              std::move(*m.mutable_payload())};
      std::string why;
      if (crc32(c.payload) != m.crc32())
        why = "CRC mismatch";
      else
        why = checkChunk(c);
      if (!why.empty()) return refuse(*ctx, stream, c, why);
      UploadStore::PutResult r;
      try {
        r = owner_.store_->put(c);  // durable before the ack below
      } catch (const InputError& e) {
        return refuse(*ctx, stream, c, e.what());
      } catch (const Error& e) {
        logger().error("store: {}", e.what());
        return grpc::Status(grpc::StatusCode::UNAVAILABLE, "store failure");
      }
      if (owner_.options_.crash_after_chunks > 0 && !r.duplicate &&
          ++stored_chunks_ >= owner_.options_.crash_after_chunks) {
        logger().warn("server: fault injection: SIGKILL after {} stored chunks",
                      stored_chunks_.load());
        ::raise(SIGKILL);
      }
      pb::ChunkAck ack;
      ack.set_seq(c.seq);
      ack.set_stored(true);
      ack.set_duplicate(r.duplicate);
      ++received;
      duplicates += r.duplicate;
      if (!stream->Write(ack)) break;
    }
    if (robot >= 0) {
      const auto seqs = owner_.store_->storedSeqs(robot, upload_id);
      const bool complete = seqs.size() == total;
      logger().info("robot {}: upload {}: {} chunks received ({} already stored), {}/{} stored{}",
                    robot, upload_id, received, duplicates, seqs.size(), total,
                    complete             ? ", complete"
                    : ctx->IsCancelled() ? ", stream cut"
                                         : "");
      if (complete) owner_.maybeFuse();
    }
    return grpc::Status::OK;
  }

  grpc::Status GetLogStatus(grpc::ServerContext* ctx, const pb::LogStatusRequest* in,
                            pb::LogStatusReply* out) override {
    if (auto s = admit(*ctx, in->robot(), "log status"); !s.ok()) return s;
    const UploadStore::LogInfo l = owner_.store_->logOf(in->robot());
    out->set_held_below(l.held_below);
    for (const auto seq : l.held_above) out->add_held_above(seq);
    out->set_ended(l.ended);
    out->set_live(owner_.live_.enabled());
    return grpc::Status::OK;
  }

  grpc::Status StreamLog(grpc::ServerContext* ctx,
                         grpc::ServerReaderWriter<pb::EntryAck, pb::LogEntry>* stream) override {
    if (!owner_.live_.enabled())
      return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                          "this server does not fuse live (its pipeline's fusion.mode is batch, or "
                          "it has no --pipeline): the agent uploads at the end");
    pb::LogEntry m;
    std::size_t received = 0, duplicates = 0;
    int robot = -1;
    while (stream->Read(&m)) {
      if (auto s = admit(*ctx, m.robot(), "log entry"); !s.ok()) return s;
      robot = m.robot();
      const WireEntry w = entryFromProto(m);
      const std::string why = crc32(w.payload) != m.crc32() ? "CRC mismatch" : checkEntry(w);
      pb::EntryAck ack;
      if (why.empty() && m.refinement()) {
        if (auto s = applyRefinement(w, ack); !s.ok()) return s;
        if (!stream->Write(ack)) break;
        continue;
      }
      bool duplicate = false;
      if (auto s = storeEntry(*ctx, w, why, stream, ack, duplicate); !s.ok()) return s;
      ++received;
      duplicates += duplicate;
      if (!stream->Write(ack)) break;
    }
    logStreamEnd(*ctx, robot, received, duplicates);
    return grpc::Status::OK;
  }

  /// A keyframe at full quality replacing the one sent at a lower quality: the final fusion
  /// rebuilds its live state from the store, so it uses this one. One that cannot be applied is
  /// answered in `ack`, not fatal (the degraded copy stays); a store failure ends the stream.
  grpc::Status applyRefinement(const WireEntry& w, pb::EntryAck& ack) {
    std::string why;
    if (w.kind != EntryKind::kKeyframe) why = "a refinement that is not a keyframe";
    try {
      if (why.empty() && !owner_.store_->refineEntry(w))
        why = "a refinement of entry " + std::to_string(w.seq) +
              ", which the server does not hold as a keyframe";
    } catch (const Error& e) {
      logger().error("store: {}", e.what());
      return grpc::Status(grpc::StatusCode::UNAVAILABLE, "store failure");
    }
    if (!why.empty())
      logger().warn("server: refinement of entry {} of robot {} not applied: {}", w.seq, w.robot,
                    why);
    else
      owner_.refined_ = true;
    ack.set_seq(w.seq);
    ack.set_stored(why.empty());
    ack.set_refinement(true);
    ack.set_error(why);
    return grpc::Status::OK;
  }

  /// Stores an entry durably (and hands it to the fusion) and fills its acknowledgement; an
  /// entry refused (`why`, or by the store) is answered and ends the stream (INVALID_ARGUMENT).
  grpc::Status storeEntry(grpc::ServerContext& ctx, const WireEntry& w, std::string why,
                          grpc::ServerReaderWriter<pb::EntryAck, pb::LogEntry>* stream,
                          pb::EntryAck& ack, bool& duplicate) {
    UploadStore::PutResult r;
    if (why.empty()) {
      try {
        r = owner_.takeEntry(w);  // durable (and handed to the fusion) before the ack
      } catch (const InputError& e) {
        why = e.what();
      } catch (const Error& e) {
        logger().error("store: {}", e.what());
        return grpc::Status(grpc::StatusCode::UNAVAILABLE, "store failure");
      }
    }
    ack.set_seq(w.seq);
    if (!why.empty()) {
      logger().warn("server: refused entry {} of robot {} from {}: {}", w.seq, w.robot,
                    describeCaller(ctx), why);
      ack.set_stored(false);
      ack.set_error(why);
      stream->Write(ack);
      return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, why);
    }
    if (owner_.options_.crash_after_chunks > 0 && !r.duplicate &&
        ++stored_chunks_ >= owner_.options_.crash_after_chunks) {
      logger().warn("server: fault injection: SIGKILL after {} stored chunks/entries",
                    stored_chunks_.load());
      ::raise(SIGKILL);
    }
    ack.set_stored(true);
    ack.set_duplicate(r.duplicate);
    if (owner_.live_.frame)
      if (const auto f = owner_.live_.frame(w.robot)) toProto(*f, ack.mutable_frame());
    duplicate = r.duplicate;
    return grpc::Status::OK;
  }

  /// Logs what a log stream brought; a robot whose log has ended may complete the fusion.
  void logStreamEnd(grpc::ServerContext& ctx, int robot, std::size_t received,
                    std::size_t duplicates) {
    if (robot < 0) {
      logger().info("server: a log stream from {} ended before its first entry",
                    describeCaller(ctx));
      return;
    }
    const UploadStore::LogInfo l = owner_.store_->logOf(robot);
    logger().info("robot {}: log stream: {} entries received ({} already stored), {} held{}", robot,
                  received, duplicates, l.entries,
                  l.ended             ? ", ended"
                  : ctx.IsCancelled() ? ", stream cut"
                                      : "");
    if (l.ended) owner_.maybeFuse();
  }

  grpc::Status PeerKeyframes(grpc::ServerContext* ctx, const pb::KeyframeRequest* in,
                             pb::KeyframeBatch* out) override {
    if (auto s = admit(*ctx, in->requester(), "peer keyframes"); !s.ok()) return s;
    if (!owner_.live_.enabled())
      return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                          "this server does not fuse live: it holds no robot's keyframes while "
                          "the robots run");
    const std::string why = keyframesFromStore(*owner_.store_, *in, out);
    if (!why.empty()) return grpc::Status(grpc::StatusCode::UNAVAILABLE, why);
    if (out->ByteSizeLong() > kMaxChunkBytes)
      return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                          "keyframes reply of " + std::to_string(out->ByteSizeLong()) +
                              " bytes exceeds the limit of " + std::to_string(kMaxChunkBytes));
    logger().info(
        "server: robot {} asked for {} keyframes of robot {} (unreachable for it): "
        "answered from the store",
        in->requester(), out->keyframes_size(), in->target());
    return grpc::Status::OK;
  }

  grpc::Status Status(grpc::ServerContext* ctx, const pb::StatusRequest*,
                      pb::ServerStatus* out) override {
    if (auto s = admit(*ctx, -1, "status"); !s.ok()) return s;
    for (const auto& u : owner_.store_->uploads()) {
      auto* r = out->add_robots();
      r->set_robot(u.robot);
      r->set_upload_id(u.upload_id);
      r->set_chunks(u.chunks);
      r->set_total(u.total);
      r->set_complete(u.complete);
      r->set_bytes(u.bytes);
      r->set_keyframes(u.keyframes);
    }
    liveStatus(out);
    out->set_expected_robots(owner_.options_.expected_robots);
    const FuseOutcome f = owner_.lastFusion();
    out->set_fused(f.ok);
    out->set_fusion_error(f.error);
    out->set_fusion_round(static_cast<std::uint32_t>(owner_.fusionRound()));
    out->set_fusion_outdated(owner_.fusionOutdated());
    for (const auto& o : f.outputs) out->add_outputs(o);
    for (const auto& o : f.failed) {
      auto* failed = out->add_failed_outputs();
      failed->set_name(o.name);
      failed->set_reason(o.reason);
    }
    std::lock_guard<std::mutex> lock(owner_.mutex_);
    out->set_finishing(owner_.finishing_);
    // A robot that asks after the fusion has learnt of it (announceFinishing).
    if ((owner_.fused_ || owner_.finishing_) && !owner_.options_.tls.insecure) {
      owner_.told_.insert(owner_.callers_->identify(*ctx).robot);
      owner_.told_cv_.notify_all();
    }
    return grpc::Status::OK;
  }

  grpc::Status Fuse(grpc::ServerContext* ctx, const pb::FuseRequest*, pb::FuseReply* out) override {
    if (auto s = admit(*ctx, -1, "fuse"); !s.ok()) return s;
    const FuseOutcome f = owner_.fuseNow();
    out->set_ok(f.ok);
    out->set_error(f.error);
    for (const auto& o : f.outputs) out->add_outputs(o);
    return grpc::Status::OK;
  }

  grpc::Status DownloadResults(grpc::ServerContext* ctx, const pb::ResultsRequest*,
                               grpc::ServerWriter<pb::ResultPiece>* writer) override {
    if (auto s = admit(*ctx, -1, "download"); !s.ok()) return s;
    const FuseOutcome f = owner_.lastFusion();
    if (!f.ok)
      return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                          f.error.empty() ? "not fused yet" : "the fusion failed: " + f.error);
    for (const auto& file : f.outputs) {
      std::ifstream in(file, std::ios::binary);
      const std::string name =
          std::filesystem::relative(file, owner_.options_.out_dir).generic_string();
      std::uint64_t offset = 0;
      std::string buf(1 << 20, '\0');
      do {
        in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
        pb::ResultPiece piece;
        piece.set_name(name);
        piece.set_offset(offset);
        piece.set_data(buf.data(), static_cast<std::size_t>(in.gcount()));
        offset += static_cast<std::uint64_t>(in.gcount());
        piece.set_last(!in);
        if (!writer->Write(piece)) return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
      } while (in);
    }
    return grpc::Status::OK;
  }

 private:
  /// Status rows of the live logs: what the server holds, how far behind the robot it is.
  void liveStatus(pb::ServerStatus* out) {
    // Also without a live fusion (a server restarted only to serve the results): which logs
    // have ended tells a restarted agent that its robot and its peers are done.
    const auto logs = owner_.store_->logs();
    std::map<int, LogSequencer::RobotState> seq;
    std::map<int, MapServer::LiveRobot> robots;
    if (owner_.live_.enabled()) {
      std::lock_guard<std::mutex> lock(owner_.live_mutex_);
      seq = owner_.sequencer_->state();
      robots = owner_.live_robots_;
    }
    const auto now_unix = std::chrono::duration_cast<std::chrono::nanoseconds>(
                              std::chrono::system_clock::now().time_since_epoch())
                              .count();
    for (const auto& l : logs) {
      auto* r = out->add_robots();
      r->set_robot(l.robot);
      r->set_live(true);
      r->set_entries(l.entries);
      r->set_keyframes(l.keyframes);
      r->set_bytes(l.bytes);
      r->set_complete(l.ended);
      r->set_ended(l.ended);
      r->set_frames(static_cast<std::uint32_t>(seq[l.robot].frames));
      r->set_links(static_cast<std::uint32_t>(seq[l.robot].links));
      const MapServer::LiveRobot& lr = robots[l.robot];
      if (!l.ended && lr.newest_made_unix_ns > 0)
        r->set_lag_s(1e-9 * static_cast<double>(now_unix - lr.newest_made_unix_ns));
      r->set_behind_entries(lr.made_total > l.entries ? lr.made_total - l.entries : 0);
      r->set_gone(lr.gone);
      if (owner_.live_.frame)
        if (const auto f = owner_.live_.frame(l.robot)) toProto(*f, r->mutable_frame());
    }
  }

  /// Who may do this: with TLS a certificate of the deployment, and for uploads the robot it
  /// names. Each refusal is logged with the rule and the caller, and its reason goes back to the
  /// caller, which reports it at once instead of retrying.
  grpc::Status admit(const grpc::ServerContext& ctx, int robot, const char* what) const {
    if (owner_.options_.tls.insecure) return grpc::Status::OK;
    const CallerCheck::Caller caller = owner_.callers_->identify(ctx);
    if (!caller.refusal.empty()) {
      logger().warn("server: refused {} from {}: {}", what, describeCaller(ctx), caller.refusal);
      return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                          caller.refusal == "no certificate"
                              ? std::string("a certificate of this deployment is required")
                              : "the server refused this process's certificate: " + caller.refusal);
    }
    if (robot >= 0 && caller.robot != robot) {
      logger().warn(
          "server: refused {} from {}: a robot certificate used for another robot's id (its "
          "certificate is robot {}, the message says robot {})",
          what, describeCaller(ctx), caller.robot, robot);
      return grpc::Status(grpc::StatusCode::PERMISSION_DENIED,
                          "certificate of robot " + std::to_string(caller.robot) +
                              " cannot act as robot " + std::to_string(robot));
    }
    return grpc::Status::OK;
  }

  grpc::Status refuse(const grpc::ServerContext& ctx,
                      grpc::ServerReaderWriter<pb::ChunkAck, pb::UploadChunk>* stream,
                      const Chunk& c, const std::string& why) {
    logger().warn("server: refused chunk {} of upload {} (robot {}) from {}: {}", c.seq,
                  c.upload_id, c.robot, describeCaller(ctx), why);
    pb::ChunkAck ack;
    ack.set_seq(c.seq);
    ack.set_stored(false);
    ack.set_error(why);
    stream->Write(ack);
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, why);
  }

  MapServer& owner_;
  std::atomic<int> stored_chunks_{0};
};

MapServer::MapServer(MapServerOptions options, FuseFunction fuse, LiveHooks live)
    : options_(std::move(options)), fuse_(std::move(fuse)), live_(std::move(live)) {
  if (const std::string why = options_.tls.validate(); !why.empty())
    throw ConfigError("server: " + why);
  if (!options_.tls.insecure && robotIdOfCertificate(options_.tls.cert_file) != 0)
    throw ConfigError(options_.tls.cert_file + " is not the server certificate (CN " +
                      std::string(kServerName) + ")");
  store_ = std::make_unique<UploadStore>(options_.store_dir, options_.sync);
  const auto uploads = store_->uploads();
  for (const auto& u : uploads)
    logger().info("store: robot {} upload {}: {}/{} chunks, {} keyframes, {} bytes{}", u.robot,
                  u.upload_id, u.chunks, u.total, u.keyframes, u.bytes,
                  u.complete ? ", complete" : "");
  if (live_.enabled()) {
    sequencer_ = std::make_unique<LogSequencer>(live_.entry);
    // A restarted server rebuilds its live state from the store: the same entries, the same
    // lanes, the same fused state.
    for (const auto& l : store_->logs()) {
      std::size_t n = 0;
      for (const auto& e : store_->entries(l.robot)) n += sequencer_->add(e);
      live_robots_[l.robot].made_total = l.entries;
      logger().info("store: robot {} log: {} entries ({} keyframes, {} bytes){}, {} replayed",
                    l.robot, l.entries, l.keyframes, l.bytes, l.ended ? ", ended" : "", n);
    }
  }
  callers_ = std::make_unique<CallerCheck>(options_.tls);
  service_ = std::make_unique<Service>(*this);
  server_ = std::make_unique<GrpcServerHolder>();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options_.listen_address, serverCredentials(options_.tls), &port_);
  builder.SetMaxReceiveMessageSize(kMaxGrpcMessageBytes);
  builder.SetMaxSendMessageSize(kMaxGrpcMessageBytes);
  builder.RegisterService(service_.get());
  server_->server = builder.BuildAndStart();
  if (!server_->server || port_ == 0)
    throw IoError("server: cannot listen on " + options_.listen_address);
  logger().info("server: listening on port {} ({}), store {}", port_,
                options_.tls.insecure ? "INSECURE: no TLS, no authentication" : "mutual TLS",
                store_->path().string());
  maybeFuse();  // everything may have arrived before a restart
  if (live_.enabled() && options_.gone_after_s > 0)
    gone_watch_ = std::thread([this] { watchGoneRobots(); });
}

MapServer::~MapServer() {
  stopping_ = true;
  shutdown();
  if (gone_watch_.joinable()) gone_watch_.join();
  if (fuse_thread_.joinable()) fuse_thread_.join();
}

UploadStore::PutResult MapServer::takeEntry(const WireEntry& w) {
  const UploadStore::PutResult r = store_->putEntry(w);
  std::lock_guard<std::mutex> lock(live_mutex_);
  const bool first = live_robots_.count(w.robot) == 0;
  LiveRobot& lr = live_robots_[w.robot];
  lr.last_entry = std::chrono::steady_clock::now();
  lr.newest_made_unix_ns = std::max(lr.newest_made_unix_ns, w.made_unix_ns);
  lr.made_total = std::max(lr.made_total, w.made_total);
  if (lr.gone) {
    logger().info("robot {}: back after it was taken as gone", w.robot);
    lr.gone = false;
  } else if (first && unseen_gone_) {
    logger().info(
        "robot {}: its first entry, after the robots that had sent nothing were taken "
        "as gone",
        w.robot);
  }
  if (r.duplicate) return r;
  if (needs_restart_ && live_.restart) {
    // A final fusion has started without this entry: the next final round, on a live state
    // rebuilt from the store, holds it (and every other entry) once.
    if (!late_)
      logger().warn(
          "robot {}: entry {} arrived after the final fusion had started without it: the server "
          "fuses again when this robot's log ends or it is gone again",
          w.robot, w.seq);
    late_ = true;
    if (!final_running_) restartLiveLocked();  // replays the store, this entry included
    return r;
  }
  sequencer_->add(w);
  return r;
}

void MapServer::restartLiveLocked() {
  needs_restart_ = false;
  live_.restart();
  sequencer_ = std::make_unique<LogSequencer>(live_.entry);
  std::size_t n = 0;
  for (const auto& l : store_->logs())
    for (const auto& e : store_->entries(l.robot)) n += sequencer_->add(e);
  logger().info("server: live state rebuilt from the store for the next final round ({} entries)",
                n);
}

std::size_t MapServer::liveRobotsDone() {
  std::set<int> done;
  for (const auto& l : store_->logs())
    if (l.ended) done.insert(l.robot);
  std::lock_guard<std::mutex> lock(live_mutex_);
  for (const auto& [robot, lr] : live_robots_)
    if (lr.gone) done.insert(robot);
  std::size_t n = done.size();
  const std::size_t expected = static_cast<std::size_t>(std::max(0, options_.expected_robots));
  if (unseen_gone_ && expected > live_robots_.size()) n += expected - live_robots_.size();
  return n;
}

void MapServer::watchGoneRobots() {
  // Once a robot's log has ended, the robots that have not ended are waited for until each has
  // been silent for gone_after_s (one that never streamed: since the server started), then they
  // are taken as gone and fused as they are: what they streamed still counts (issue 22).
  using Clock = std::chrono::steady_clock;
  while (!stopping_) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    if (late_) maybeFuse();  // a round that had to wait for the one before it to end
    if (options_.expected_robots <= 0) continue;
    std::set<int> ended;
    for (const auto& l : store_->logs())
      if (l.ended) ended.insert(l.robot);
    if (ended.empty()) continue;
    bool newly_gone = false;
    {
      std::lock_guard<std::mutex> lock(live_mutex_);
      const auto now = Clock::now();
      auto silent = [&](Clock::time_point last) {
        const auto since = last == Clock::time_point{} ? started_ : std::max(started_, last);
        return std::chrono::duration<double>(now - since).count() >= options_.gone_after_s;
      };
      const std::size_t expected = static_cast<std::size_t>(options_.expected_robots);
      const std::size_t unseen =
          !unseen_gone_ && expected > live_robots_.size() ? expected - live_robots_.size() : 0;
      std::vector<int> waiting;  // neither ended nor gone
      bool all_silent = unseen == 0 || silent({});
      for (const auto& [robot, lr] : live_robots_) {
        if (ended.count(robot) || lr.gone) continue;
        waiting.push_back(robot);
        all_silent = all_silent && silent(lr.last_entry);
      }
      if (!all_silent || (waiting.empty() && unseen == 0)) continue;
      for (const int robot : waiting) {
        live_robots_[robot].gone = true;
        logger().warn(
            "robot {}: nothing for {:.0f} s while the others have ended: taken as gone; the "
            "final fusion uses what it streamed",
            robot, options_.gone_after_s);
      }
      if (unseen > 0) {
        unseen_gone_ = true;
        logger().warn(
            "{} of the {} expected robots sent nothing in the {:.0f} s since the server started "
            "while the others have ended: taken as gone; the final fusion runs without them",
            unseen, expected, options_.gone_after_s);
      }
      newly_gone = true;
    }
    if (newly_gone) maybeFuse();
  }
}

void MapServer::shutdown() {
  if (server_ && server_->server) {
    server_->server->Shutdown(deadlineIn(2.0));
  }
}

void MapServer::wait() {
  server_->server->Wait();
}

FuseOutcome MapServer::lastFusion() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return last_;
}

bool MapServer::waitFused(double timeout_s, int round) {
  std::unique_lock<std::mutex> lock(mutex_);
  return fused_cv_.wait_for(lock,
                            std::chrono::milliseconds(static_cast<long long>(timeout_s * 1e3)),
                            [&] { return fused_ && fused_round_ >= round; });
}

int MapServer::fusionRound() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return fused_round_;
}

bool MapServer::fusionOutdated() const {
  return late_;
}

bool MapServer::announceFinishing(double grace_s) {
  // Told: asked for the status after the fusion (fused, all uploads complete: an agent leaves
  // then) or after this announcement (finishing).
  std::set<int> robots;
  for (const auto& u : store_->latestCompleteUploads()) robots.insert(u.robot);
  for (const auto& l : store_->logs())
    if (l.ended) robots.insert(l.robot);
  std::unique_lock<std::mutex> lock(mutex_);
  finishing_ = true;
  logger().info("server: finishing; telling {} robots before exiting (at most {:.0f} s)",
                robots.size(), grace_s);
  const bool all = told_cv_.wait_for(
      lock, std::chrono::milliseconds(static_cast<long long>(grace_s * 1e3)), [&] {
        return std::all_of(robots.begin(), robots.end(), [&](int r) { return told_.count(r) > 0; });
      });
  if (!all) logger().info("server: not every robot asked for the status within {:.0f} s", grace_s);
  return all;
}

void MapServer::maybeFuse() {
  if (options_.expected_robots <= 0) return;
  const std::size_t done =
      live_.enabled() ? liveRobotsDone() : store_->latestCompleteUploads().size();
  if (static_cast<int>(done) < options_.expected_robots) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (fusing_ || (fused_ && !late_)) return;
  fusing_ = true;
  if (fuse_thread_.joinable()) fuse_thread_.join();
  fuse_thread_ = std::thread([this] { fuseNow(); });
}

FuseOutcome MapServer::fuseNow() {
  LiveHooks::FinalRound round;
  if (live_.enabled()) {
    std::lock_guard<std::mutex> lock(live_mutex_);
    // A live state that a final fusion used up (or that entries after it made outdated) is
    // rebuilt from the store first.
    // Keyframes refined at full quality since the live state was built: the final round is made
    // from the store's copies.
    if ((needs_restart_ || refined_.exchange(false)) && live_.restart) restartLiveLocked();
    needs_restart_ = true;
    final_running_ = true;
    late_ = false;
    for (const auto& [robot, lr] : live_robots_)
      if (lr.gone) round.gone.push_back(robot);
    const std::size_t expected = static_cast<std::size_t>(std::max(0, options_.expected_robots));
    if (unseen_gone_ && expected > live_robots_.size())
      round.unseen_gone = static_cast<int>(expected - live_robots_.size());
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    round.round = ++round_;
  }
  FuseOutcome outcome;
  try {
    FuseResult r = live_.enabled() ? fuseLiveLogs(round) : fuseUploads();
    outcome.outputs = std::move(r.outputs);
    outcome.failed = std::move(r.failed);
    outcome.ok = true;
    logger().info(
        "server: fusion done{}, {} outputs{}",
        round.round > 1 ? " (final round " + std::to_string(round.round) + ")" : std::string(),
        outcome.outputs.size(),
        outcome.failed.empty() ? std::string()
                               : ", " + std::to_string(outcome.failed.size()) + " failed");
  } catch (const std::exception& e) {
    outcome.error = e.what();
    logger().error("server: fusion failed: {}", e.what());
  }
  if (live_.enabled()) {
    std::lock_guard<std::mutex> lock(live_mutex_);
    final_running_ = false;
    // Entries came while it ran: the live state goes on from the whole store at once.
    if (late_ && needs_restart_ && live_.restart) restartLiveLocked();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  last_ = outcome;
  fusing_ = false;
  fused_ = fused_ || outcome.ok;
  if (outcome.ok) fused_round_ = round.round;
  fused_cv_.notify_all();
  return outcome;
}

FuseResult MapServer::fuseLiveLogs(const LiveHooks::FinalRound& round) {
  if (round.round > 1)
    logger().info(
        "server: final fusion of the live logs, round {} (robots came back after they "
        "were taken as gone)",
        round.round);
  else
    logger().info("server: final fusion of the live logs");
  return live_.finish(*store_, round);
}

FuseResult MapServer::fuseUploads() {
  std::vector<fusion::RobotUpload> uploads;
  for (const auto& u : store_->latestCompleteUploads())
    uploads.push_back(assembleUpload(store_->chunks(u.robot, u.upload_id)));
  if (uploads.empty()) throw InputError("no complete upload yet");
  logger().info("server: fusing {} robots", uploads.size());
  if (!fuse_) throw UnavailableError("this server has no fusion configured (--pipeline)");
  return fuse_(std::move(uploads));
}

}  // namespace mapfuse::net
