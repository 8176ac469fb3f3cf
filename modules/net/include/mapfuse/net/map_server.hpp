#pragma once
// The server of `mapfuse serve` (docs/distributed.md): receives uploads into the UploadStore,
// reports what it holds, runs the fusion when every expected robot has finished (or on a Fuse
// call) and serves the outputs for download.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/net/download.hpp"
#include "mapfuse/net/grpc_transport.hpp"
#include "mapfuse/net/log_entry.hpp"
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
  /// chunks or log entries, before acknowledging the last one (0 = never).
  int crash_after_chunks = 0;
  /// Live: a robot whose log has not ended and from which nothing came for this long, while every
  /// other expected robot has ended, is taken as gone for good: the final fusion runs with what
  /// it streamed (0: wait for it forever).
  double gone_after_s = 0.0;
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

/// Live operation (`serve` with a live pipeline): the server hands what it stores to a fusion
/// that runs while the robots stream.
struct LiveHooks {
  /// Each robot's entries, each once, in lane order (LogSequencer), renumbered per robot;
  /// called with the server's lock held, also for the replay of the store at start-up.
  std::function<void(fusion::StreamEntry)> entry;
  /// Every expected robot's log has ended (or the robot is gone): the final fusion.
  std::function<FuseResult(const UploadStore&)> finish;
  /// The robot's group in the last live fusion; nullopt while it is in none (optional).
  std::function<std::optional<SharedFrame>(int robot)> frame;
  bool enabled() const { return static_cast<bool>(entry); }
};

struct FuseOutcome {
  bool ok = false;                   ///< fused and wrote its outputs (maybe not all: `failed`)
  std::string error;                 ///< the fusion failed as a whole: why
  std::vector<std::string> outputs;  ///< files written
  std::vector<FailedOutput> failed;  ///< outputs that failed (ok: a partial result)
};

class MapServer {
 public:
  /// Opens the store, starts listening. Throws IoError / ConfigError.
  MapServer(MapServerOptions options, FuseFunction fuse = {}, LiveHooks live = {});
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
  FuseResult fuseLiveLogs();  ///< the final fusion of the robots' live logs (fuseNow, live)
  FuseResult fuseUploads();   ///< the latest complete upload of every robot (fuseNow, batch)
  /// Live: stores and sequences one entry (the caller acknowledges it).
  UploadStore::PutResult takeEntry(const WireEntry& entry);
  /// Live robots that have ended, or are gone (gone_after_s).
  std::set<int> liveRobotsDone();
  void watchGoneRobots();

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

  // Live.
  LiveHooks live_;
  std::mutex live_mutex_;  ///< the sequencer and the hooks' entry()
  std::unique_ptr<LogSequencer> sequencer_;
  struct LiveRobot {
    std::chrono::steady_clock::time_point last_entry{};
    std::int64_t newest_made_unix_ns = 0;
    std::uint64_t made_total = 0;
    bool gone = false;
  };
  std::map<int, LiveRobot> live_robots_;  ///< under live_mutex_
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::atomic<bool> stopping_{false};
  std::thread gone_watch_;
};

}  // namespace mapfuse::net
