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
#include <string>
#include <thread>
#include <vector>

#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/store.hpp"

namespace mapfuse::net {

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

/// Fuses the robots' uploads (robot ascending) and writes the outputs into the out dir; returns
/// the files written. Provided by the caller (the app wires mapfuse::fuseAndWrite).
using FuseFunction = std::function<std::vector<std::string>(std::vector<fusion::RobotUpload>)>;

struct FuseOutcome {
  bool ok = false;
  std::string error;
  std::vector<std::string> outputs;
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
  /// Blocks until shutdown() (from another thread or a signal handler thread).
  void wait();
  void shutdown();

 private:
  class Service;
  void maybeFuse();  ///< starts the fusion in the background when all expected robots are done

  MapServerOptions options_;
  FuseFunction fuse_;
  std::unique_ptr<UploadStore> store_;
  std::unique_ptr<Service> service_;
  std::unique_ptr<class GrpcServerHolder> server_;
  int port_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable fused_cv_;
  bool fusing_ = false, fused_ = false;
  FuseOutcome last_;
  std::thread fuse_thread_;
};

}  // namespace mapfuse::net
