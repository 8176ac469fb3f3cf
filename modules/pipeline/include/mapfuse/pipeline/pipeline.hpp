#pragma once
// A pipeline as written in YAML (docs/pipelines.md), and the function that runs it:
//
//   robots: [{id, name, grabber: {type, params}}]   where frames come from
//   poses: ground_truth | slam                       where each frame's pose comes from
//   slam: {keypoints, refiner, graph, optimizer}     the SLAM stages (poses: slam)
//   mapper: {type, params}                           how frames become one map
//   outputs: {map: {type, params}, snapshots, trajectories}
//   playback: {speed, queue}                         recordings at their timestamps (optional)
//
// Everything is checked when the pipeline is loaded (unknown names, keys, wrong types), before
// any frame is read.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <yaml-cpp/yaml.h>
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse {

class GraphBuilder;

enum class PoseSource {
  kGroundTruth,  ///< the dataset's poses (replay): the map shows the data, not an estimate
  kSlam,         ///< each robot's own RGB-D SLAM (paper §III.A); ground truth only scores it
};

/// The SLAM stages of each robot (paper §III.A): features + RANSAC, refinement, keyframe graph.
struct SlamSpec {
  StageSpec keypoints;  ///< keypoint_registration (orb, sift, akaze)
  StageSpec refiner;    ///< refiner (gicp, icp, fast_gicp)
  StageSpec graph;      ///< graph_builder (keyframe_graph)
  StageSpec optimizer;  ///< optimizer (ceres, pcl_lum, pcl_elch)
};

struct RobotSpec {
  int id = 1;
  std::string name;  ///< "robot<id>" unless given
  /// Where its frames come from. Unset (type "") for a robot of the `simulate:` scene: the
  /// runner reads the simulator's folder for it (tum grabber).
  StageSpec grabber;
  /// A robot of the `simulate:` scene, also once its grabber has been set to the rendering (the
  /// fusion's carve step takes its body from the scene).
  bool simulated = false;
  SlamSpec slam;                  ///< the pipeline's slam stages, with this robot's overrides
  std::string ground_truth_file;  ///< set for simulated robots: their groundtruth.txt
};

/// When the server fuses (docs/fusion.md "Live mode").
enum class FusionMode {
  kLive,   ///< while the robots run, from their streams, and once more at the end (default)
  kBatch,  ///< once, from the robots' uploads after they have all finished
};

/// Multi-robot fusion (paper §III.D): the server's fuser and the optimizer it uses.
struct FusionSpec {
  StageSpec fuser;      ///< fuser (link_node)
  StageSpec optimizer;  ///< optimizer of the merged graph (ceres, pcl_lum)
  StageSpec refiner;    ///< optional: dense refinement after the fusion (fast_gicp, ...)
  FusionMode mode = FusionMode::kLive;
  YAML::Node live;   ///< the `fusion.live:` section (LiveFusionParams), may be null
  YAML::Node carve;  ///< `carve:` (fusion::BodyCarveParams): robots out of each other's maps
  bool enabled() const { return !fuser.type.empty(); }
};

/// A simulated scene rendered before the run (`simulate:`), so simulated pipelines need no data.
struct SimulateSpec {
  std::string scene;              ///< scene file, relative to the pipeline file or absolute
  int frames = 0;                 ///< frames per robot; 0 = the scene's
  std::vector<std::string> sets;  ///< scene overrides "key=value"
  std::string cache_dir;          ///< where the rendering is kept; "" = <out>/sim
  bool enabled() const { return !scene.empty(); }
};

struct OutputSpec {
  StageSpec map;                       ///< exporter; type "" means no map file
  std::string map_file = "map.ply";    ///< file name inside the output folder
  std::vector<std::string> snapshots;  ///< views: "top", "perspective"
  bool trajectories = true;            ///< trajectory_<robot>.txt per robot
  int snapshot_width = 1280;
  int snapshot_height = 960;
};

struct PipelineSpec {
  std::string name;
  std::vector<std::string> plugins;
  std::vector<RobotSpec> robots;
  PoseSource poses = PoseSource::kGroundTruth;
  SlamSpec slam;  ///< used when poses == kSlam
  StageSpec mapper;
  OutputSpec outputs;
  StageSpec detector;     ///< detector stage (type "" = none)
  YAML::Node links;       ///< the `links:` section (LinkExchangeParams), may be null
  YAML::Node codec;       ///< the `codec:` section (keyframe codec options), may be null
  FusionSpec fusion;      ///< set for multi-robot pipelines
  SimulateSpec simulate;  ///< set for simulated pipelines
  YAML::Node playback;  ///< the `playback:` section (PlaybackParams: real-time pacing), may be null
};

/// Parses and checks the pipeline's shape; loads its plugin libraries into `registry`.
PipelineSpec parsePipeline(const Config& cfg, PluginRegistry& registry);

/// One robot's SLAM stack: the graph builder with its keypoint, refiner and optimizer stages.
std::unique_ptr<GraphBuilder> createSlam(const Config& cfg, PluginRegistry& registry,
                                         const SlamSpec& slam, int robot_id);

/// The same for one robot, with its overrides.
std::unique_ptr<GraphBuilder> createSlam(const Config& cfg, PluginRegistry& registry,
                                         const RobotSpec& robot);

/// Checks the multi-robot sections (detector, links, codec, fusion) by building their stages.
void validateMultiRobot(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec);

/// Builds every stage once (so parameter errors surface) without reading any frame.
void validatePipeline(const Config& cfg, PluginRegistry& registry);

struct RunOptions {
  std::string out_dir = "out";
  bool progress = true;                ///< progress bar when stderr is a terminal
  std::vector<std::string> overrides;  ///< the --set values cfg was loaded with, for report.json
};

struct RunSummary {
  nlohmann::json report;             ///< what report.json holds
  std::vector<std::string> outputs;  ///< files written
};

/// Runs the pipeline and writes its outputs (each atomically) into options.out_dir.
RunSummary runPipeline(const Config& cfg, PluginRegistry& registry, const RunOptions& options);

}  // namespace mapfuse
