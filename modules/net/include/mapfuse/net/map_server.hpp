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
  /// Live: once at least one robot's log has ended and every other expected robot has sent
  /// nothing for this long (one that never sent anything: since the server started), those
  /// robots are taken as gone and the final fusion runs with what they streamed (0: wait for
  /// them forever). A robot taken as gone that streams again is taken into a new final round
  /// (docs/distributed.md "A robot that is gone, and one that comes back").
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
  /// Every expected robot's log has ended (or the robot is gone): the final fusion. `round`
  /// counts the final fusions of this process (1, then 2, ... when robots taken as gone came
  /// back), `gone` lists the robots taken as gone (ids; a robot that never streamed is not
  /// known by id and is counted in `unseen_gone`).
  struct FinalRound {
    int round = 1;
    std::vector<int> gone;
    int unseen_gone = 0;
  };
  std::function<FuseResult(const UploadStore&, const FinalRound&)> finish;
  /// A final fusion ran without entries that arrived later (a robot taken as gone came back):
  /// drop the live state; the server then replays its whole store into it, as at a restart, so
  /// the next final round holds every entry exactly once. Called with the server's live lock
  /// held, never while finish() runs.
  std::function<void()> restart;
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
  /// Blocks until a fusion has finished (true) or `timeout_s` passed (false); with `round` > 1,
  /// until that final round (live) has finished.
  bool waitFused(double timeout_s, int round = 1);
  /// Final fusions run so far (live: a robot taken as gone that came back makes another).
  int fusionRound() const;
  /// Live: entries arrived after the last final fusion had started (a robot taken as gone came
  /// back): another final round follows when its log ends or it is gone again.
  bool fusionOutdated() const;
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
  /// The final fusion of the robots' live logs (fuseNow, live).
  FuseResult fuseLiveLogs(const LiveHooks::FinalRound& round);
  FuseResult fuseUploads();  ///< the latest complete upload of every robot (fuseNow, batch)
  /// Live: stores and sequences one entry (the caller acknowledges it).
  UploadStore::PutResult takeEntry(const WireEntry& entry);
  /// How many expected robots are done: their log ended, or they are gone (gone_after_s).
  std::size_t liveRobotsDone();
  void watchGoneRobots();
  /// Live, with live_mutex_ held: a fresh live state from the whole store (LiveHooks::restart).
  void restartLiveLocked();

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
  int round_ = 0;        ///< fusions started
  int fused_round_ = 0;  ///< the round of the last fusion that succeeded
  std::set<int> told_;   ///< robots that asked for the status since the fusion or finishing_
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
  // Final rounds (under live_mutex_): a final fusion finishes the live state, so an entry that
  // arrives after one started needs a fresh one (needs_restart_) and another round (late_).
  bool unseen_gone_ = false;          ///< expected robots that never streamed are taken as gone
  bool final_running_ = false;        ///< a final fusion runs on the live state
  bool needs_restart_ = false;        ///< a final fusion has used the live state up
  std::atomic<bool> late_{false};     ///< entries arrived after the last final fusion started
  std::atomic<bool> refined_{false};  ///< stored keyframes refined since the live state was built
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::atomic<bool> stopping_{false};
  std::thread gone_watch_;
};

}  // namespace mapfuse::net
