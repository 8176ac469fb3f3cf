#include "mapfuse/net/download.hpp"

#include <chrono>
#include <fstream>
#include <memory>
#include <thread>

#include "credentials_grpc.hpp"
#include "mapfuse.grpc.pb.h"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "retry.hpp"

namespace mapfuse::net {
namespace {

/// A name the server sent, as a path under `out_dir`: relative, without "..", not empty.
std::filesystem::path safeTarget(const std::filesystem::path& out_dir, const std::string& name) {
  const std::filesystem::path rel(name);
  bool ok = !name.empty() && rel.is_relative() && !rel.has_root_name();
  for (const auto& part : rel) ok = ok && part != ".." && part != ".";
  if (!ok)
    throw InputError("download: the server sent the file name '" + name +
                     "', which is not a plain relative path; refused");
  return out_dir / rel;
}

/// One file being received: pieces append to the temporary file, the last one commits it.
struct Incoming {
  std::string name;
  std::unique_ptr<AtomicFile> file;
  std::ofstream out;
  std::uint64_t written = 0;
};

/// The server's status once its last fusion has written its outputs (maybe not all of them),
/// polled for up to `o.wait_for_fusion_s`. Throws at once when the last fusion failed as a whole,
/// with the server's reason: waiting would not change it.
pb::ServerStatus waitForFusion(pb::MapServer::Stub& stub, const DownloadOptions& o,
                               const FarEnd& far_end) {
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<long long>(o.wait_for_fusion_s * 1e3));
  for (;;) {
    pb::StatusRequest request;
    pb::ServerStatus reply;
    callWithRetries(
        o.retry, "status of the server at " + o.server_address,
        [&] {
          grpc::ClientContext ctx;
          ctx.set_deadline(deadlineIn(o.retry.call_deadline_s));
          reply.Clear();
          return stub.Status(&ctx, request, &reply);
        },
        &far_end);
    const bool over = std::chrono::steady_clock::now() >= until;
    // A live server whose robot, taken as gone, came back fuses again: with time left, the
    // download waits for that round instead of fetching one that lacks the robot's entries.
    if (reply.fused() && reply.fusion_outdated() && !over) {
      logger().info(
          "download: the server's final round {} is outdated (a robot taken as gone "
          "streamed again); waiting for the next round",
          reply.fusion_round());
      std::this_thread::sleep_for(std::chrono::seconds(1));
      continue;
    }
    if (reply.fused()) {
      if (reply.fusion_outdated())
        logger().warn(
            "download: the server's final round {} is outdated (a robot taken as gone "
            "streamed again, another round follows); downloading it anyway",
            reply.fusion_round());
      return reply;
    }
    if (!reply.fusion_error().empty())
      throw UnavailableError("download: the fusion of the server at " + o.server_address +
                             " failed: " + reply.fusion_error());
    if (over)
      throw UnavailableError(
          "download: the server at " + o.server_address + " has not fused yet" +
          (o.wait_for_fusion_s > 0 ? std::string() : " (wait for the fusion with --wait-s)"));
    logger().info("download: waiting for the server's fusion ({} of {} robots complete)",
                  reply.robots_size(), reply.expected_robots());
    std::this_thread::sleep_for(std::chrono::seconds(1));
  }
}

}  // namespace

DownloadReport downloadResults(const DownloadOptions& o, const std::filesystem::path& out_dir) {
  if (const std::string why = o.tls.validate(); !why.empty()) throw ConfigError("download: " + why);
  if (o.server_address.empty()) throw ConfigError("download: no server address (--server)");
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw IoError(out_dir.string() + ": cannot create (" + ec.message() + ")");
  auto stub = pb::MapServer::NewStub(makeChannel(o.server_address, o.tls, kServerName));
  const FarEnd far_end{o.server_address, o.tls, kServerName};
  const pb::ServerStatus status = waitForFusion(*stub, o, far_end);
  std::vector<FailedOutput> failed;
  for (const auto& f : status.failed_outputs()) failed.push_back({f.name(), f.reason()});

  const std::string what = "download from the server at " + o.server_address;
  Backoff backoff(o.retry, what, &far_end);
  for (;;) {
    DownloadReport report;
    report.failed = failed;
    grpc::ClientContext ctx;
    // Generous: the outputs (a map of tens of MB) travel in 1 MiB pieces.
    ctx.set_deadline(deadlineIn(o.retry.call_deadline_s * 20));
    auto reader = stub->DownloadResults(&ctx, pb::ResultsRequest());
    Incoming cur;
    pb::ResultPiece piece;
    try {
      while (reader->Read(&piece)) {
        if (!cur.file) {
          cur.name = piece.name();
          const auto target = safeTarget(out_dir, cur.name);
          std::filesystem::create_directories(target.parent_path(), ec);
          if (ec)
            throw IoError(target.parent_path().string() + ": cannot create (" + ec.message() + ")");
          cur.file = std::make_unique<AtomicFile>(target.string());
          cur.out.open(cur.file->tempPath(), std::ios::binary | std::ios::trunc);
          if (!cur.out) throw IoError(cur.file->tempPath() + ": cannot write");
          cur.written = 0;
        } else if (piece.name() != cur.name) {
          throw InputError(what + ": a piece of '" + piece.name() + "' arrived before '" +
                           cur.name + "' ended");
        }
        if (piece.offset() != cur.written)
          throw InputError(what + ": '" + cur.name + "' piece at offset " +
                           std::to_string(piece.offset()) + ", expected " +
                           std::to_string(cur.written));
        cur.out.write(piece.data().data(), static_cast<std::streamsize>(piece.data().size()));
        cur.written += piece.data().size();
        if (piece.last()) {
          cur.out.close();
          if (!cur.out) throw IoError(cur.file->tempPath() + ": write failed");
          cur.file->commit();
          report.files.push_back(cur.file->path());
          report.bytes += cur.written;
          cur = Incoming();
        }
      }
    } catch (...) {
      ctx.TryCancel();  // end the call cleanly before its reader goes away
      (void)reader->Finish();
      throw;
    }
    const grpc::Status finished = reader->Finish();
    if (finished.ok()) {
      if (cur.file) throw InputError(what + ": the stream ended inside '" + cur.name + "'");
      return report;
    }
    if (finished.error_code() == grpc::StatusCode::FAILED_PRECONDITION)
      throw UnavailableError(what + ": " + finished.error_message());
    if (!backoff.retryAfter(finished)) backoff.fail(finished);  // a cut stream: start again
  }
}

}  // namespace mapfuse::net
