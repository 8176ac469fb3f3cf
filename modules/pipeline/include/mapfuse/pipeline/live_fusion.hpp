#pragma once
// Live fusion (docs/fusion.md "Live mode"): a server thread that feeds the robots' stream entries
// into a FusionSession while the robots run. Entries are coalesced: at most every `period_s` the
// thread adds what arrived, decodes the new keyframes, fuses again if a graph changed (warm-started
// from the last fusion, the links decided again only when they changed; without the dense
// refinement unless `live.refine`) and integrates the new keyframes into the live map (and again
// those that moved). At most every `publish_period_s` it publishes the live outputs:
// <out>/<live.folder>/ with map, trajectories, fused graph and report.json ("version" increasing
// by one per publication). A publication replaces the whole folder at once (a directory swap), so
// a reader never sees files of two versions side by side. The map file, the costly one, is
// written at most every `map_publish_period_s` (and on request and at the end) and only when the
// map changed; other versions hard-link the previous version's file (report.json's
// map.file_version says which version wrote it).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <ctime>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/core/timing.hpp"
#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/pipeline/fusion_session.hpp"

namespace mapfuse {

class LiveFusion final : public fusion::StreamSink {
 public:
  /// Starts the server thread. `out_dir` is the run's output folder.
  LiveFusion(FusionSession& session, LiveFusionParams params, const std::string& out_dir);
  ~LiveFusion() override;  ///< stops the thread (finish() first to keep every entry)
  LiveFusion(const LiveFusion&) = delete;
  LiveFusion& operator=(const LiveFusion&) = delete;

  /// Queues an entry for the server thread (any thread).
  void onEntry(const fusion::StreamEntry& entry) override;
  /// Publishes on request (any thread): waits until the server thread has added every entry
  /// queued so far, fused, mapped and written a new version; returns that version. Returns at
  /// once after finish().
  std::uint64_t publishNow();
  /// Runs a last round with every entry received and stops the thread. The session is then the
  /// caller's (the final fusion runs on it).
  void finish();
  /// Publishes the session's state as the last version (after the final fusion).
  void publishFinal();

  std::uint64_t version() const;
  /// Per robot, as of the last publication (any thread): frames, keyframes, links, bytes,
  /// keyframes in the map and behind it, lag (FusionSession::status()).
  std::vector<RobotLogStatus> status() const;
  /// The groups of the last published version (robots, each robot's T_reference_robot) and that
  /// version (any thread): what the server tells each robot of its shared frame.
  struct PublishedGroups {
    std::uint64_t version = 0;
    std::vector<fusion::RobotGroup> groups;
  };
  PublishedGroups groups() const;
  /// report.json's `live` section: rounds, fusions, map rebuilds, versions, per-keyframe latency
  /// from its creation on the robot to its points in a published map (p50/p95), CPU of the server
  /// thread (total and per keyframe), entries and bytes, errors.
  nlohmann::json report() const;

 private:
  struct Pending {
    NodeId id;
    std::int64_t made_ns = 0;
    std::int64_t received_ns = 0;       ///< when the server got it (onEntry)
    std::int64_t received_cpu_ns = -1;  ///< the server thread's CPU clock then (-1: unknown)
    int rounds_missed = 0;              ///< rounds after it was added that did not map it
    bool missed_for_group = false;      ///< at the last of those its robot was in another group
  };
  /// A version's map file written on a thread of its own (the rounds go on meanwhile); the next
  /// publication after it is done links it into its folder.
  struct MapWrite {
    PointCloudRGB cloud;
    std::string folder;  ///< holds the map file
    std::uint64_t revision = 0, version = 0;
    std::vector<Pending> covered;  ///< keyframes in it, not yet in a published map
    std::atomic<bool> done{false};
    bool ok = false;
    std::string error;
    double cpu_s = 0.0;  ///< the writing thread's CPU
  };
  /// Waits for the map write in flight (if any) and takes it.
  std::shared_ptr<MapWrite> takeMapWrite();
  struct Queued {
    fusion::StreamEntry entry;
    std::int64_t received_ns = 0;
    std::int64_t received_cpu_ns = -1;
  };
  void loop();
  /// Adds what arrived, fuses, maps; publishes when publish_period_s has passed or `requested`.
  /// Returns whether it published.
  bool round(bool requested);
  /// `requested` (publishNow(), the final version): a changed map is written even before
  /// map_publish_period_s has passed.
  /// `final`: the last version, published by publishFinal() on the caller's thread.
  void publish(bool requested, bool final = false);

  FusionSession& session_;
  LiveFusionParams params_;
  std::string dir_;  ///< the live folder

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable served_cv_;
  std::deque<Queued> queue_;
  bool stop_ = false;
  std::uint64_t requested_ = 0, served_ = 0;  ///< publishNow() requests made and served

  // Server thread only (then the caller's after finish()).
  std::vector<Pending> waiting_;      ///< keyframes received, not yet in the fused map
  std::vector<Pending> unpublished_;  ///< in the fused map, not yet in a published folder
  TimingStats latency_ms_;            ///< keyframe made → its points in the fused map
  TimingStats publish_latency_ms_;    ///< keyframe made → in a published live folder
  // The latency's parts, per keyframe in the fused map: made → received by the server thread's
  // queue (arrival), → start of the round that mapped it (queue: the period, the rounds before,
  // the rounds it missed), → mapped (round: add, decode, fuse, live map of that round).
  TimingStats arrival_ms_, queue_ms_, mapping_round_ms_;
  /// The latency of the keyframes that never missed a round for want of a link (their robot was
  /// in the largest group already): what the server adds, without the wait for the robots to meet.
  TimingStats latency_in_group_ms_;
  /// Per keyframe in the fused map: the server thread's CPU time from its arrival to its mapping
  /// (what a core of its own would take, without the period's wait; load does not inflate it).
  TimingStats server_cpu_to_map_ms_;
  std::size_t waited_for_graph_ = 0;     ///< keyframes that missed a round: no fused node yet
  std::size_t waited_for_group_ = 0;     ///< ... their robot not in the largest group yet
  StageTimes round_ms_;                  ///< per round, wall: add, decode, fuse, live_map, publish
  double publish_cpu_s_ = 0.0;           ///< the server thread's CPU in publish()
  double final_publish_cpu_s_ = 0.0;     ///< the CPU of the final publication (caller's thread)
  std::shared_ptr<MapWrite> map_write_;  ///< in flight, or done and not linked yet
  std::thread map_writer_;
  std::size_t background_map_writes_ = 0;
  double map_writer_cpu_s_ = 0.0;              ///< the map writes' threads' CPU (server CPU too)
  std::map<std::string, double> stage_cpu_s_;  ///< the session's steps' CPU in the live rounds
  std::chrono::steady_clock::time_point last_publish_{};
  std::chrono::steady_clock::time_point last_map_publish_{};
  bool map_in_folder_ = false;      ///< the published folder holds a map file
  std::uint64_t map_revision_ = 0;  ///< FusionSession::mapRevision() of that file
  std::uint64_t map_version_ = 0;   ///< the version that wrote it
  std::size_t map_writes_ = 0, map_reuses_ = 0;
  std::size_t rounds_ = 0, entries_ = 0, keyframes_ = 0, bytes_ = 0;
  std::size_t keyframe_bytes_ = 0, graph_entries_ = 0, graph_bytes_ = 0;
  double cpu_s_ = 0.0;  ///< the server thread's CPU
  std::vector<std::string> errors_;
  std::uint64_t version_ = 0;
  std::vector<RobotLogStatus> status_;  ///< as of the last publication (version_mutex_)
  PublishedGroups groups_;              ///< as of the last publication (version_mutex_)
  mutable std::mutex version_mutex_;
  std::atomic<clockid_t> thread_clock_{CLOCK_THREAD_CPUTIME_ID};  ///< the server thread's CPU
  std::atomic<bool> thread_clock_known_{false};
  std::thread thread_;  // last: starts after everything above exists
};

}  // namespace mapfuse
