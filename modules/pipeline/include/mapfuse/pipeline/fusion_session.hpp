#pragma once
// The server side of a multi-robot pipeline (paper §III.D; docs/fusion.md) as one long-lived
// object whose steps have names:
//
//   log entries / uploads → decode → fuse → refine → carve → map → outputs
//
// It holds the robots' replicated logs (per robot: its keyframes, kept encoded and decoded when a
// step needs one, and its latest graph with link-nodes and frame poses), the groups, the fused
// graph and the maps. The batch fusion is the
// session fed whole uploads, each step run once. A live run (LiveFusion, live_fusion.hpp) feeds it
// entries while the robots run: keyframes are checked (decoded once) as they arrive and integrated
// into the fused map once; the graphs are fused again only when one changed; a map is rebuilt only
// when a keyframe it holds moved by more than a threshold. Everything is a function of the entries
// held, so a state "as of" given sequence numbers is reproducible.
#include <cstdint>
#include <ctime>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/core/config.hpp"
#include "mapfuse/core/params.hpp"
#include "mapfuse/core/point_cloud.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/fusion/fuser.hpp"
#include "mapfuse/fusion/keyframe_images.hpp"
#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

namespace mapfuse {

class Mapper;
class Exporter;
class OutputWriter;

/// `fusion.live:` of a pipeline: how the server fuses while the robots run.
struct LiveFusionParams {
  double period_s = 0.5;          ///< fuse and update the live map at most this often
  double publish_period_s = 2.0;  ///< write <out>/<folder>/ at most this often (and at the end)
  /// Write the live map file at most this often (and on request and at the end); a version in
  /// between, or one whose map has not changed since the last written, links the file of the
  /// version before instead of writing it (the same file, no copy).
  double map_publish_period_s = 10.0;
  /// A keyframe already in the live map whose fused pose moves by more than this is integrated
  /// again at its new pose (voxel: taken out at the old pose first; TSDF, OctoMap: the map is
  /// rebuilt). Smaller moves stay in the live map as they are; the final map is built from
  /// scratch at the final poses.
  double reintegrate_translation_m = 0.05;
  double reintegrate_rotation_deg = 2.0;
  /// Run the fusion's dense refinement (fusion.refiner) in live rounds too; the final fusion
  /// always runs it when one is configured.
  bool refine = false;
  /// A round re-integrates at most this many moved keyframes (the ones that moved most first);
  /// the others wait for the next rounds, which come after the new keyframes of those rounds.
  /// 0: no limit. Only the live map's look mid-run depends on it, never the final map.
  int max_reintegrations_per_round = 4;
  std::string folder = "live";  ///< the live outputs, inside the output folder

  template <class V>
  void visit(V& v) {
    v.param("period_s", period_s, "s",
            "Add what the robots streamed, fuse and update the live map at most this often.");
    v.param("publish_period_s", publish_period_s, "s",
            "Write the live outputs folder at most this often (and once at the end).");
    v.param("map_publish_period_s", map_publish_period_s, "s",
            "Write the live map file at most this often (and on request and at the end); other "
            "versions, and those whose map did not change, link the previous version's file.");
    v.param("reintegrate_translation_m", reintegrate_translation_m, "m",
            "A keyframe in the live map whose fused pose moves more than this is integrated again "
            "at the new pose (voxel: moved out and in; tsdf, octomap: the live map is rebuilt).");
    v.param("reintegrate_rotation_deg", reintegrate_rotation_deg, "deg", "... or turns this much.");
    v.param("max_reintegrations_per_round", max_reintegrations_per_round, "",
            "Moved keyframes integrated again per round at most (the most moved first; the rest "
            "in the next rounds, after their new keyframes); 0: no limit.");
    v.param("refine", refine, "",
            "Also run the dense refinement in live rounds (the final fusion always does).");
    v.param("folder", folder, "", "Folder of the live outputs inside the output folder.");
  }
  std::string validate() const;
};

/// What the server produced, for report.json and the tests.
struct FusionOutputs {
  fusion::FusionResult fusion;
  std::map<int, Trajectory> trajectories;  ///< per robot, every frame, in its group's frame
  nlohmann::json report;
  std::vector<std::string> outputs;             ///< files written
  std::map<std::string, std::string> failures;  ///< output name → why it was not written
  /// Per robot: its keyframes' decode time, thread CPU ms per keyframe (measured as they are
  /// decoded for the fusion; a figure a busy machine does not inflate).
  std::map<int, double> decode_cpu_ms_per_keyframe;
};

/// One robot's share of the session: what the server holds of it and how far the fused map is
/// behind it (report.json `robots`, the live report, the server's Status).
struct RobotLogStatus {
  int robot = 0;
  std::string name;
  std::uint64_t entries = 0;         ///< entries held (next seq)
  std::size_t keyframes = 0;         ///< keyframes received
  std::size_t nodes = 0;             ///< nodes of its graph
  std::size_t frames = 0;            ///< frames with a pose (its graph's frame poses)
  std::size_t links = 0;             ///< link-nodes it found
  std::size_t bytes = 0;             ///< bytes of the entries received
  std::int64_t lost = -1;            ///< frames whose tracking the robot lost (-1: not told)
  std::size_t keyframes_in_map = 0;  ///< of its keyframes, in the fused map
  /// Keyframes received but not yet in the fused map (in a group other than the largest, or not
  /// fused yet): the lag in keyframes, clock-free.
  std::size_t keyframes_behind = 0;
  /// Seconds from when the robot made the oldest of those keyframes to `now_ns` (0 when none is
  /// behind). The robot's stamps are its steady clock: comparable on one machine only.
  double lag_s = 0.0;
  bool ended = false;
  std::int64_t last_made_ns = 0;  ///< when the robot made its last entry (steady clock)
  nlohmann::json toJson() const;
};

class FusionSession {
 public:
  /// Builds the fusion stages of `spec` (throws ConfigError without a `fusion:` section).
  FusionSession(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec);
  ~FusionSession();
  FusionSession(const FusionSession&) = delete;
  FusionSession& operator=(const FusionSession&) = delete;

  // --- The log -------------------------------------------------------------------------------
  /// One entry of a robot's log. A robot's entries come in seq order; one held already (a resent
  /// entry) is ignored and false returned; a gap, an entry after the end or of an unknown robot
  /// is an InputError.
  bool add(const fusion::StreamEntry& entry);
  /// A robot's whole log at once: its upload (graph, links, frames, keyframes), then its end.
  void addUpload(fusion::RobotUpload upload);
  /// Ground truth per robot (scores the fused trajectories); otherwise the frames' own.
  void setGroundTruth(std::map<int, Trajectory> ground_truth);

  // --- The steps -----------------------------------------------------------------------------
  /// Decodes the keyframes received since the last call once (one thread per robot): a bad one
  /// fails here, and their decode time is measured. They stay encoded; the steps below decode
  /// a keyframe when they need it and let it go (keyframeStats()).
  void decode();
  /// Fuses the robots' latest graphs (eq. 1–5, link rejection, joint optimization, and the dense
  /// refinement when `refine` and a refiner is configured) when a graph changed since the last
  /// fusion; returns whether it ran. Link-nodes to nodes not received yet wait for them. An
  /// unrefined (live) round starts from the last solution; a refined one (the final fusion, or
  /// a live round with `live.refine`) from scratch, as the batch fusion does: its result depends
  /// only on the logs, not on when earlier rounds ran.
  bool fuse(bool refine = true);
  /// Robots' bodies out of each other's keyframes at the fused poses (`fusion.carve`); the final
  /// fusion runs it before map(), live rounds do not.
  void carve();
  /// Batch: the fused map of the largest group and every robot's own map, from scratch.
  void map();
  /// Live: the fused map of the largest group, incrementally. Each new keyframe is integrated
  /// once; a mapped keyframe whose fused pose moved by more than live.reintegrate_* is taken out
  /// at its old pose and integrated at the new one (voxel); a map kind that cannot take a frame
  /// out (TSDF, OctoMap) is rebuilt from the stored keyframes instead. Keyframes of robots that
  /// left the group are taken out (or the map rebuilt) the same way.
  /// `max_moves` > 0: at most that many moved keyframes are integrated again (those that moved
  /// most first); liveMovesPending() then says whether some wait.
  void updateLiveMap(const LiveFusionParams& params, int max_moves = 0);
  /// Called with each keyframe right after its points went into the live map.
  using OnIntegrated = std::function<void(const NodeId&)>;
  /// The first part of updateLiveMap() alone: the new keyframes integrated (or, when the map must
  /// be rebuilt, all of it); the re-integrations and removals are left to the next
  /// updateLiveMap(). A live round puts new keyframes into the map before it moves old ones.
  void addToLiveMap(const LiveFusionParams& params, const OnIntegrated& on_integrated = {});
  /// Whether the last updateLiveMap() left moved keyframes for later (its `max_moves`).
  bool liveMovesPending() const { return live_moves_pending_; }

  // --- Outputs -------------------------------------------------------------------------------
  /// After fuse() and map(): maps, native map formats, trajectories, keyframe poses, graphs and
  /// snapshots, each on its own through `out`; then the report's body (without report.json).
  FusionOutputs writeOutputs(OutputWriter& out);
  /// The live outputs (map, trajectories, fused graph, report.json with `version`, the robots'
  /// status as of `now_ns` and the keys of `extra`) into `out`. With `reuse_map_from` (a folder
  /// holding the map file of an earlier version, written in version `map_version`), the map file
  /// is a hard link to that one (a copy where links fail) instead of being written again.
  /// Returns whether the folder holds a map file.
  bool writeLiveOutputs(OutputWriter& out, std::uint64_t version,
                        const nlohmann::json& extra = nlohmann::json::object(),
                        std::int64_t now_ns = 0, const std::string& reuse_map_from = "",
                        std::uint64_t map_version = 0);
  /// A live version's content, copied from the session (the fusion's thread) so that another
  /// thread can write it while the session goes on: trajectories, fused graph, report body.
  struct LiveOutputs {
    std::uint64_t version = 0;
    std::map<std::string, Trajectory> trajectories;  ///< by robot name
    PoseGraph graph;
    nlohmann::json report;  ///< report.json without map.file_* and outputs
    bool has_map = false;   ///< a map exists (live or final) and the pipeline exports one
  };
  LiveOutputs liveOutputs(std::uint64_t version, const nlohmann::json& extra = {},
                          std::int64_t now_ns = 0) const;
  /// Writes `o` into `out`: the map file from `cloud` when given, else a hard link to the one in
  /// `reuse_map_from` (written in version `map_version`). Reads only the session's pipeline and
  /// exporter: may run on another thread beside the session's steps. Returns whether the folder
  /// holds a map file.
  bool writeLiveOutputs(OutputWriter& out, LiveOutputs& o, const PointCloudRGB* cloud,
                        const std::string& reuse_map_from, std::uint64_t map_version) const;
  /// The map the live outputs show: the final one after map(), else the live one (empty
  /// before either).
  PointCloudRGB currentMapCloud();
  /// A frozen copy of the live map to extract on another thread (Mapper::snapshot()); null after
  /// map() (the final map is extracted already) or when the map kind has none.
  std::unique_ptr<Mapper> liveMapSnapshot();

  /// The live map as a point cloud (empty before the first updateLiveMap()).
  PointCloudRGB liveMapCloud();

  // --- State ---------------------------------------------------------------------------------
  bool allEnded() const;
  /// Edges of the robots' latest graphs, together.
  std::size_t edges() const;
  /// Per robot, as of `now_ns` (steady clock; 0: lag_s left 0).
  std::vector<RobotLogStatus> status(std::int64_t now_ns = 0) const;
  const fusion::FusionResult& result() const { return result_; }
  std::size_t fusions() const { return fusions_; }
  /// Of the fusions, those that decided the links and grouped the robots again, and those whose
  /// optimization started from the previous fusion's poses.
  std::size_t regroupings() const { return regroupings_; }
  std::size_t warmFusions() const { return warm_fusions_; }
  /// Whether a fusion starts from the previous one (default true; false: every fusion from
  /// scratch, as the batch fusion).
  void setWarmStart(bool warm) { warm_start_ = warm; }
  std::size_t mapRebuilds() const { return rebuilds_; }
  /// Keyframes integrated into the live map (each new one once, plus the re-integrations), and
  /// of those the re-integrations of keyframes that moved by more than the thresholds.
  std::size_t liveIntegrations() const { return live_integrations_; }
  std::size_t liveReintegrations() const { return live_reintegrations_; }
  /// Changes of the map the live outputs show (live map updates that changed it, the final
  /// map()): equal revisions, the same map.
  std::uint64_t mapRevision() const { return map_revision_; }
  /// The live map (null before the first updateLiveMap()).
  const Mapper* liveMap() const { return live_.get(); }
  /// CPU seconds of the calling threads per step ("decode", "fuse", "map", "snapshots", ...).
  const std::map<std::string, double>& cpuSeconds() const { return cpu_s_; }
  const StageTimes& times() const { return times_; }
  /// The keyframe store's counters: decodes, cache hits, the most decoded images alive at once.
  fusion::KeyframeStoreStats keyframeStats() const { return store_->stats(); }
  const PipelineSpec& spec() const { return spec_; }
  /// Whether keyframe `id` is in the fused map (the live one, or the final one after map()).
  bool inMap(const NodeId& id) const;
  /// Which CPU clock the steps' cpuSeconds() read: the process's (default; every thread, right
  /// when nothing else runs) or the calling thread's (a live server thread beside the robots).
  void setCpuClock(clockid_t clock) { cpu_clock_ = clock; }

 private:
  struct Log;
  Log& log(int robot);
  std::vector<Log*> robotsWithGraph();
  std::map<int, Trajectory> fusedTrajectories() const;
  std::map<int, Trajectory> groundTruth() const;
  void writeMaps(OutputWriter& out, nlohmann::json& map_report);
  void writeTrajectoriesAndGraphs(OutputWriter& out, const std::map<int, Trajectory>& traj);
  /// Joint ATE per group; with `plots`, also each group's plot (ate_group<k>.png).
  nlohmann::json accuracyReport(const std::map<int, Trajectory>& traj,
                                OutputWriter* plots = nullptr) const;
  nlohmann::json fusionReport() const;
  nlohmann::json linksReport() const;
  nlohmann::json refinementReport() const;
  std::string nameOf(int robot) const;
  enum class LiveMapStep { kAll, kAddNew };
  /// What the live map holds against what it should: keyframes of `group` (sorted) to add, those
  /// that moved (the farthest first), those to take out.
  struct LiveMapPlan {
    std::vector<NodeId> add, move, remove;
  };
  LiveMapPlan planLiveMap(const LiveFusionParams& params, const std::vector<int>& group) const;
  void updateLiveMap(const LiveFusionParams& params, LiveMapStep step, int max_moves,
                     const OnIntegrated& on_integrated);

  const Config& cfg_;
  PluginRegistry& registry_;
  PipelineSpec spec_;
  std::unique_ptr<fusion::Fuser> fuser_;
  std::unique_ptr<fusion::Fuser> unrefined_;  ///< the same without the refiner (live rounds)
  std::unique_ptr<Exporter> exporter_;
  std::map<int, std::unique_ptr<Log>> logs_;      ///< robot id ascending
  std::unique_ptr<fusion::KeyframeStore> store_;  ///< every robot's keyframes, encoded
  std::map<int, Trajectory> ground_truth_;
  bool graphs_changed_ = false;
  bool links_changed_ = false;  ///< link-nodes changed since the last fusion (regroup)
  bool warm_start_ = true;      ///< fusions start from the last one (setWarmStart)
  std::size_t fused_links_ = 0, fused_robots_ = 0;  ///< usable links, robots of the last fusion
  std::size_t regroupings_ = 0, warm_fusions_ = 0;
  bool last_full_ = false;  ///< the last fusion was a final one (fuse(true))
  clockid_t cpu_clock_ = CLOCK_PROCESS_CPUTIME_ID;
  std::size_t fusions_ = 0, rebuilds_ = 0;
  fusion::FusionResult result_;
  // Batch maps (map()).
  std::unique_ptr<Mapper> fused_;
  PointCloudRGB fused_cloud_;
  std::map<int, PointCloudRGB> robot_clouds_;
  bool merged_from_robot_maps_ = false;
  nlohmann::json carve_report_;
  // The live map (updateLiveMap()): the pose each keyframe was integrated at.
  std::unique_ptr<Mapper> live_;
  std::vector<int> live_group_;
  std::map<NodeId, Eigen::Isometry3d> live_integrated_;
  std::size_t live_integrations_ = 0, live_reintegrations_ = 0;
  bool live_moves_pending_ = false;
  std::uint64_t map_revision_ = 0;
  StageTimes times_;
  std::map<std::string, double> cpu_s_;
};

/// The last steps of every fusion: decode what is left, fuse (with the refinement), map from
/// scratch, write the outputs through `out` (not report.json); the report gets
/// server_wall_time_s and server_cpu_s.
FusionOutputs finishFusion(FusionSession& session, OutputWriter& out);

/// The embedded and served batch fusion: a FusionSession fed whole uploads, every step once, the
/// outputs through `out` (report.json is the caller's: it adds its own sections, then
/// out.writeReport()). `ground_truth` (per robot, optional) scores the fused trajectories.
FusionOutputs fuseAndWrite(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
                           std::vector<fusion::RobotUpload> uploads, OutputWriter& out,
                           const std::map<int, Trajectory>& ground_truth = {});

/// The same, parsing the pipeline and writing into options.out_dir (without report.json).
FusionOutputs fuseAndWrite(const Config& cfg, PluginRegistry& registry,
                           std::vector<fusion::RobotUpload> uploads, const RunOptions& options,
                           const std::map<int, Trajectory>& ground_truth = {});

}  // namespace mapfuse
