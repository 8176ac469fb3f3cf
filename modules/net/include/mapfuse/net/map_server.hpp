#pragma once
// The server of `mapfuse serve` (docs/distributed.md): receives uploads into the UploadStore,
// reports what it holds, runs the fusion when every expected robot has finished (or on a Fuse
// call) and serves the outputs for download.
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/download.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/store.hpp"

namespace mapfuse::net {

class CallerCheck;

struct MapServerOptions {
  std::string listen_address = "127.0.0.1:0";
  std::filesystem::path store_dir;
  std::filesystem::path out_dir;  ///< where the fusion writes (DownloadResults serves it)
  TlsOptions tls;
  int expected_robots = 0;  ///< fuse when this many robots have complete uploads (0: on Fuse)
  UploadStore::Sync sync = UploadStore::Sync::kFull;
  /// Fault injection for the crash tests: SIGKILL this process right after storing this many
  /// chunks, before acknowledging the last one (0 = never).
  int crash_after_chunks = 0;
};

/// What a fusion wrote: the files, and the outputs that failed one at a time.
struct FuseResult {
  FuseResult() = default;
  FuseResult(std::vector<std::string> files)  // NOLINT: a fusion that lists only its files
      : outputs(std::move(files)) {}
  std::vector<std::string> outputs;
  std::vector<FailedOutput> failed;
};

/// Fuses the robots' uploads (robot ascending) and writes the outputs into the out dir; returns
/// the files written and the outputs that failed. Throws when the fusion fails as a whole.
/// Provided by the caller (the app wires mapfuse::fuseAndWrite).
using FuseFunction = std::function<FuseResult(std::vector<fusion::RobotUpload>)>;

struct FuseOutcome {
  bool ok = false;                   ///< fused and wrote its outputs (maybe not all: `failed`)
  std::string error;                 ///< the fusion failed as a whole: why
  std::vector<std::string> outputs;  ///< files written
  std::vector<FailedOutput> failed;  ///< outputs that failed (ok: a partial result)
};

class MapServer {
 public:
  /// Opens the store, starts listening. Throws IoError / ConfigError.
  MapServer(MapServerOptions options, FuseFunction fuse = {});
  ~MapServer();
  MapServer(const MapServer&) = delete;
  MapServer& operator=(const MapServer&) = delete;

  int port() const { return port_; }
  const UploadStore& store() const { return *store_; }
  /// Runs the fusion now on the latest complete upload of every robot (blocking).
  FuseOutcome fuseNow();
  /// Blocks until a fusion has finished (true) or `timeout_s` passed (false).
  bool waitFused(double timeout_s);
  /// The last fusion, if any.
  FuseOutcome lastFusion() const;
  /// For a server about to exit after its fusion (serve --exit-after-fuse): from now on Status
  /// says "finishing", and this blocks until every robot whose upload the server holds complete
  /// has asked for the status since the fusion or this call (none will then wait for a server
  /// that is gone), or `grace_s` passed. Returns true when every robot was told.
  bool announceFinishing(double grace_s);
  /// Blocks until shutdown() (from another thread or a signal handler thread).
  void wait();
  void shutdown();

 private:
  class Service;
  void maybeFuse();  ///< starts the fusion in the background when all expected robots are done

  MapServerOptions options_;
  FuseFunction fuse_;
  std::unique_ptr<UploadStore> store_;
  std::unique_ptr<CallerCheck> callers_;  ///< checks callers' certificates
  std::unique_ptr<Service> service_;
  std::unique_ptr<class GrpcServerHolder> server_;
  int port_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable fused_cv_, told_cv_;
  bool fusing_ = false, fused_ = false, finishing_ = false;
  std::set<int> told_;  ///< robots that asked for the status since the fusion or finishing_
  FuseOutcome last_;
  std::thread fuse_thread_;
};

}  // namespace mapfuse::net
