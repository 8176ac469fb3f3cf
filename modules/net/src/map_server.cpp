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
    out->set_expected_robots(owner_.options_.expected_robots);
    const FuseOutcome f = owner_.lastFusion();
    out->set_fused(f.ok);
    out->set_fusion_error(f.error);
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

MapServer::MapServer(MapServerOptions options, FuseFunction fuse)
    : options_(std::move(options)), fuse_(std::move(fuse)) {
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
}

MapServer::~MapServer() {
  shutdown();
  if (fuse_thread_.joinable()) fuse_thread_.join();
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

bool MapServer::waitFused(double timeout_s) {
  std::unique_lock<std::mutex> lock(mutex_);
  return fused_cv_.wait_for(lock,
                            std::chrono::milliseconds(static_cast<long long>(timeout_s * 1e3)),
                            [&] { return fused_; });
}

bool MapServer::announceFinishing(double grace_s) {
  // Told: asked for the status after the fusion (fused, all uploads complete: an agent leaves
  // then) or after this announcement (finishing).
  std::set<int> robots;
  for (const auto& u : store_->latestCompleteUploads()) robots.insert(u.robot);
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
  if (static_cast<int>(store_->latestCompleteUploads().size()) < options_.expected_robots) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (fusing_ || fused_) return;
  fusing_ = true;
  if (fuse_thread_.joinable()) fuse_thread_.join();
  fuse_thread_ = std::thread([this] { fuseNow(); });
}

FuseOutcome MapServer::fuseNow() {
  FuseOutcome outcome;
  try {
    std::vector<fusion::RobotUpload> uploads;
    for (const auto& u : store_->latestCompleteUploads())
      uploads.push_back(assembleUpload(store_->chunks(u.robot, u.upload_id)));
    if (uploads.empty()) throw InputError("no complete upload yet");
    logger().info("server: fusing {} robots", uploads.size());
    if (!fuse_) throw UnavailableError("this server has no fusion configured (--pipeline)");
    FuseResult r = fuse_(std::move(uploads));
    outcome.outputs = std::move(r.outputs);
    outcome.failed = std::move(r.failed);
    outcome.ok = true;
    logger().info("server: fusion done, {} outputs{}", outcome.outputs.size(),
                  outcome.failed.empty()
                      ? std::string()
                      : ", " + std::to_string(outcome.failed.size()) + " failed");
  } catch (const std::exception& e) {
    outcome.error = e.what();
    logger().error("server: fusion failed: {}", e.what());
  }
  std::lock_guard<std::mutex> lock(mutex_);
  last_ = outcome;
  fusing_ = false;
  fused_ = fused_ || outcome.ok;
  fused_cv_.notify_all();
  return outcome;
}

}  // namespace mapfuse::net
