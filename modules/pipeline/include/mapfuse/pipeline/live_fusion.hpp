#pragma once
// Live fusion (docs/fusion.md "Live mode"): a server thread that feeds the robots' stream entries
// into a FusionSession while the robots run. Entries are coalesced: at most every `period_s` the
// thread adds what arrived, decodes the new keyframes, fuses again if a graph changed (warm-started
// from the last fusion, the links decided again only when they changed; without the dense
// refinement unless `live.refine`), integrates the new keyframes into the live map, then at most
// `max_reintegrations_per_round` of those that moved (the rest in the next rounds, after their new
// keyframes). At most every `publish_period_s` it publishes the live outputs:
// <out>/<live.folder>/ with map, trajectories, fused graph and report.json ("version" increasing
// by one per publication). The server thread only takes a snapshot of the version (and, when the
// map file is due, the map's points); a publisher thread writes it, so rounds never wait for the
// disk. A publication replaces the whole folder at once (a directory swap), so a reader never
// sees files of two versions side by side. The map file, the costly one, is written at most every
// `map_publish_period_s` (and on request and at the end) and only when the map changed; other
// versions hard-link the previous version's file (report.json's map.file_version says which
// version wrote it).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <ctime>
#include <deque>
#include <functional>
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

  /// For tests: called on the publisher thread before it writes a version in the background.
  void setPublishGate(std::function<void()> gate);

 private:
  struct Pending {
    NodeId id;
    std::int64_t made_ns = 0;
    std::int64_t received_ns = 0;       ///< when the server got it (onEntry)
    std::int64_t received_cpu_ns = -1;  ///< the server thread's CPU clock then (-1: unknown)
    int rounds_missed = 0;              ///< rounds after it was added that did not map it
    bool missed_for_group = false;      ///< at the last of those its robot was in another group
  };
  /// A version to write: taken on the server thread, written by the publisher (or the caller).
  struct Publication {
    FusionSession::LiveOutputs outputs;
    std::unique_ptr<PointCloudRGB> cloud;  ///< the map file's points; null: link the last file
    std::unique_ptr<Mapper> frozen;        ///< ... or a frozen map to take them from (writer)
    std::uint64_t revision = 0;            ///< FusionSession::mapRevision() of the map file
    std::vector<Pending> covered;          ///< keyframes whose points its map file holds
    PublishedGroups groups;
    bool final = false, background = false;
  };
  struct Queued {
    fusion::StreamEntry entry;
    std::int64_t received_ns = 0;
    std::int64_t received_cpu_ns = -1;
  };
  void loop();
  /// Adds what arrived, fuses, maps (new keyframes first, then some of the moved ones);
  /// publishes when publish_period_s has passed or `requested`. Returns whether it published.
  bool round(bool requested);
  /// The round's entries into the session; new keyframes join waiting_.
  void addEntries(const std::deque<Queued>& entries);
  /// Decode, fuse, integrate the new keyframes, each one's latency taken right after its
  /// integration. Returns whether a fusion ran.
  bool mapNewKeyframes(std::int64_t round_start);
  /// The latencies of the keyframes now in the map (`integrated`: when each went in, wall and
  /// the thread's CPU); the others wait for a later round.
  void takeLatencies(std::int64_t round_start,
                     const std::map<NodeId, std::pair<std::int64_t, std::int64_t>>& integrated);
  /// Publishes when due; a background publication still in flight makes it wait for a round
  /// after it is done (publish_waiting_). Returns whether it published.
  bool maybePublish(bool requested);
  /// `requested` (publishNow(), the final version): a changed map is written even before
  /// map_publish_period_s has passed, and the version is written on the calling thread.
  /// `final`: the last version, published by publishFinal() on the caller's thread.
  void publish(bool requested, bool final = false);
  /// What a version holds, taken from the session (the thread that owns it).
  std::shared_ptr<Publication> snapshot(bool requested, bool final);
  /// Writes the version and swaps it in (any thread; one at a time).
  void write(Publication& pub);
  /// Waits for the background publication (if any).
  void joinPublisher();
  void addError(const std::string& what);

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
  // The latency's parts, per keyframe in the fused map: made → received by the server thread's
  // queue (arrival), → start of the round that mapped it (queue: the period, the rounds before,
  // the rounds it missed), → its integration (round: add, decode, fuse, the live map of that
  // round up to it).
  TimingStats arrival_ms_, queue_ms_, mapping_round_ms_;
  /// The latency of the keyframes that never missed a round for want of a link (their robot was
  /// in the largest group already): what the server adds, without the wait for the robots to meet.
  TimingStats latency_in_group_ms_;
  /// Of the keyframes that missed rounds for want of a link: made → in the fused map.
  TimingStats latency_before_link_ms_;
  /// Per keyframe in the fused map: the server thread's CPU time from its arrival to its mapping
  /// (what a core of its own would take, without the period's wait; load does not inflate it).
  TimingStats server_cpu_to_map_ms_;
  std::size_t waited_for_graph_ = 0;  ///< keyframes that missed a round: no fused node yet
  std::size_t waited_for_group_ = 0;  ///< ... their robot not in the largest group yet
  StageTimes round_ms_;               ///< per round, wall: add, decode, fuse, live_map, publish
  double publish_cpu_s_ = 0.0;        ///< the server thread's CPU in publish() (the snapshot)
  std::map<std::string, double> stage_cpu_s_;  ///< the session's steps' CPU in the live rounds
  std::chrono::steady_clock::time_point last_publish_{};
  std::chrono::steady_clock::time_point last_map_publish_{};
  bool moves_pending_ = false;       ///< moved keyframes left for the next rounds
  bool publish_waiting_ = false;     ///< a due version waits for the publisher
  std::uint64_t versions_made_ = 0;  ///< versions snapshotted (version_: published)
  std::size_t rounds_ = 0, entries_ = 0, keyframes_ = 0, bytes_ = 0;
  std::size_t keyframe_bytes_ = 0, graph_entries_ = 0, graph_bytes_ = 0;
  double cpu_s_ = 0.0;  ///< the server thread's CPU

  // The published folder: written by the publication (publisher thread or caller), read by the
  // server thread's snapshot only once the publisher is joined.
  bool map_in_folder_ = false;      ///< the published folder holds a map file
  std::uint64_t map_revision_ = 0;  ///< FusionSession::mapRevision() of that file
  std::uint64_t map_version_ = 0;   ///< the version that wrote it
  std::thread publisher_;
  std::atomic<bool> publisher_done_{true};
  std::function<void()> publish_gate_;  ///< setPublishGate()
  // What the publications did (pub_mutex_): any thread reads it through report().
  mutable std::mutex pub_mutex_;
  struct PublishStats {
    TimingStats latency_ms;  ///< keyframe made → in a published live folder
    StageTimes wall_ms;      ///< per publication: publish_with_map, publish_without_map, ...
    std::size_t map_writes = 0, map_writes_in_background = 0, map_reuses = 0;
    double publisher_cpu_s = 0.0;        ///< the publisher thread's CPU (server CPU too)
    double final_cpu_s = 0.0;            ///< the final publication's (the caller's thread)
    std::vector<Pending> not_published;  ///< covered by a version whose map file failed
    std::vector<std::string> errors;
  } pub_;

  std::uint64_t version_ = 0;           ///< the last published version (version_mutex_)
  std::vector<RobotLogStatus> status_;  ///< as of the last round (version_mutex_)
  PublishedGroups groups_;              ///< as of the last publication (version_mutex_)
  mutable std::mutex version_mutex_;
  std::atomic<clockid_t> thread_clock_{CLOCK_THREAD_CPUTIME_ID};  ///< the server thread's CPU
  std::atomic<bool> thread_clock_known_{false};
  std::thread thread_;  // last: starts after everything above exists
};

}  // namespace mapfuse
