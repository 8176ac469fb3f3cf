// Parsing and checking of a pipeline YAML (docs/pipelines.md). Everything a user can get wrong
// in the file is found here, before any frame is read.
#include <algorithm>
#include <filesystem>

#include "mapfuse/core/error.hpp"
#include "mapfuse/graph/graph_builder.hpp"
#include "mapfuse/graph/optimizer.hpp"
#include "mapfuse/io/exporter.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/mapping/mapper.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

#include "mapfuse/core/params.hpp"
#include "mapfuse/pipeline/frame_queue.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/refiner.hpp"
#if MAPFUSE_HAVE_SIM
#include "mapfuse/sim/scene.hpp"
#endif

namespace mapfuse {
namespace fs = std::filesystem;

namespace {

const EnumTable<PoseSource> kPoseSources{{"ground_truth", PoseSource::kGroundTruth},
                                         {"slam", PoseSource::kSlam}};

SlamSpec parseSlamOverrides(const Config& cfg, const YAML::Node& node, const SlamSpec& base,
                            const std::string& what) {
  SlamSpec s = base;
  if (!node) return s;
  checkKeys(cfg, node, {"keypoints", "refiner", "graph", "optimizer"}, what);
  if (node["keypoints"]) s.keypoints = parseStageSpec(cfg, node["keypoints"], what + ".keypoints");
  if (node["refiner"]) s.refiner = parseStageSpec(cfg, node["refiner"], what + ".refiner");
  if (node["graph"]) s.graph = parseStageSpec(cfg, node["graph"], what + ".graph");
  if (node["optimizer"]) s.optimizer = parseStageSpec(cfg, node["optimizer"], what + ".optimizer");
  return s;
}

RobotSpec parseRobot(const Config& cfg, const YAML::Node& node, std::size_t index,
                     bool grabber_optional) {
  const std::string what = "robots[" + std::to_string(index) + "]";
  checkKeys(cfg, node, {"id", "name", "grabber", "slam"}, what);
  RobotSpec r;
  r.id = static_cast<int>(index) + 1;
  if (node["id"]) {
    try {
      r.id = node["id"].as<int>();
    } catch (const YAML::Exception&) {
      throw ConfigError(cfg.where(node["id"]) + ": " + what + ".id must be an integer");
    }
    if (r.id < 1) throw ConfigError(cfg.where(node["id"]) + ": " + what + ".id must be >= 1");
  }
  r.name = node["name"] ? node["name"].as<std::string>() : "robot" + std::to_string(r.id);
  if (node["grabber"] || !grabber_optional)
    r.grabber = parseStageSpec(cfg, require(cfg, node, "grabber", what), what + ".grabber");
  return r;
}

OutputSpec parseOutputs(const Config& cfg, const YAML::Node& node) {
  OutputSpec out;
  out.map.type = "ply";
  if (!node) return out;
  checkKeys(cfg, node,
            {"map", "map_file", "snapshots", "trajectories", "snapshot_width", "snapshot_height"},
            "outputs");
  try {
    if (node["map"]) {
      if (node["map"].IsNull() || (node["map"].IsScalar() && node["map"].Scalar() == "none"))
        out.map.type.clear();
      else
        out.map = parseStageSpec(cfg, node["map"], "outputs.map");
    }
    if (node["map_file"]) out.map_file = node["map_file"].as<std::string>();
    if (node["snapshots"]) out.snapshots = node["snapshots"].as<std::vector<std::string>>();
    if (node["trajectories"]) out.trajectories = node["trajectories"].as<bool>();
    if (node["snapshot_width"]) out.snapshot_width = node["snapshot_width"].as<int>();
    if (node["snapshot_height"]) out.snapshot_height = node["snapshot_height"].as<int>();
  } catch (const YAML::BadConversion& e) {
    throw ConfigError(cfg.file() + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": wrong type in outputs: " + e.msg);
  }
  for (const auto& v : out.snapshots)
    if (v != "top" && v != "perspective")
      throw ConfigError(cfg.where(node["snapshots"]) + ": unknown snapshot view '" + v +
                        "'; valid views: top, perspective");
  if (out.map_file.empty() || out.map_file.find('/') != std::string::npos)
    throw ConfigError(cfg.where(node["map_file"]) + ": outputs.map_file must be a plain file name");
  return out;
}

SlamSpec parseSlam(const Config& cfg, const YAML::Node& node) {
  if (!node)
    throw ConfigError(cfg.where(cfg.root()) +
                      ": poses: slam needs a `slam:` section with keypoints, refiner, graph and "
                      "optimizer stages");
  checkKeys(cfg, node, {"keypoints", "refiner", "graph", "optimizer"}, "slam");
  SlamSpec s;
  s.keypoints = parseStageSpec(cfg, require(cfg, node, "keypoints", "slam"), "slam.keypoints");
  s.refiner = parseStageSpec(cfg, require(cfg, node, "refiner", "slam"), "slam.refiner");
  s.graph = parseStageSpec(cfg, require(cfg, node, "graph", "slam"), "slam.graph");
  s.optimizer = parseStageSpec(cfg, require(cfg, node, "optimizer", "slam"), "slam.optimizer");
  return s;
}

FusionSpec parseFusion(const Config& cfg, const YAML::Node& node) {
  FusionSpec f;
  if (!node) return f;
  checkKeys(cfg, node, {"fuser", "optimizer", "refiner", "mode", "live", "carve"}, "fusion");
  f.fuser = parseStageSpec(cfg, require(cfg, node, "fuser", "fusion"), "fusion.fuser");
  f.optimizer = parseStageSpec(cfg, require(cfg, node, "optimizer", "fusion"), "fusion.optimizer");
  if (node["refiner"]) f.refiner = parseStageSpec(cfg, node["refiner"], "fusion.refiner");
  if (const YAML::Node mode = node["mode"]) {
    const std::string m = mode.IsScalar() ? mode.as<std::string>() : std::string();
    if (m == "live")
      f.mode = FusionMode::kLive;
    else if (m == "batch")
      f.mode = FusionMode::kBatch;
    else
      throw ConfigError(cfg.where(mode) + ": fusion.mode must be live or batch");
  }
  if (node["live"]) f.live = node["live"];
  if (node["carve"]) f.carve = node["carve"];
  return f;
}

SimulateSpec parseSimulate(const Config& cfg, const YAML::Node& node) {
  SimulateSpec s;
  if (!node) return s;
  checkKeys(cfg, node, {"scene", "frames", "set", "cache_dir"}, "simulate");
  try {
    std::string scene = require(cfg, node, "scene", "simulate").as<std::string>();
    fs::path p(scene);
    if (p.is_relative() && !cfg.file().empty() && !fs::exists(p))
      p = fs::path(cfg.file()).parent_path() / p;
    s.scene = p.lexically_normal().string();
    if (node["frames"]) s.frames = node["frames"].as<int>();
    if (node["set"]) s.sets = node["set"].as<std::vector<std::string>>();
    if (node["cache_dir"]) s.cache_dir = node["cache_dir"].as<std::string>();
  } catch (const YAML::BadConversion& e) {
    throw ConfigError(cfg.file() + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": wrong type in simulate: " + e.msg);
  }
  if (!fs::is_regular_file(s.scene))
    throw ConfigError(cfg.where(node["scene"]) + ": simulate.scene: no scene file '" + s.scene +
                      "'");
  if (s.frames < 0) throw ConfigError(cfg.where(node["frames"]) + ": simulate.frames must be >= 0");
  return s;
}

}  // namespace

namespace {
PipelineSpec parsePipelineChecked(const Config& cfg, PluginRegistry& registry);
}  // namespace

PipelineSpec parsePipeline(const Config& cfg, PluginRegistry& registry) {
  // Every value is read with yaml-cpp's as<T>(); a map or list where a scalar belongs (e.g.
  // `poses: {type: x}`) must be a ConfigError with its position, not an escaping yaml-cpp type.
  try {
    return parsePipelineChecked(cfg, registry);
  } catch (const YAML::BadConversion& e) {
    throw ConfigError(cfg.file() + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": wrong type: " + e.msg);
  }
}

namespace {

/// `plugins:` — each library is loaded (once per registry, however often the pipeline is parsed).
std::vector<std::string> loadPlugins(const Config& cfg, const YAML::Node& node,
                                     PluginRegistry& registry) {
  std::vector<std::string> plugins;
  if (!node) return plugins;
  if (!node.IsSequence())
    throw ConfigError(cfg.where(node) + ": plugins must be a list of library paths");
  for (const auto& p : node) {
    plugins.push_back(p.as<std::string>());
    try {
      registry.loadLibrary(plugins.back());
    } catch (const ConfigError& e) {
      throw ConfigError(cfg.where(p) + ": " + e.what());
    }
  }
  return plugins;
}

std::vector<RobotSpec> parseRobots(const Config& cfg, const YAML::Node& robots,
                                   bool grabber_optional) {
  std::vector<RobotSpec> out;
  if (!robots) return out;
  if (!robots.IsSequence() || robots.size() == 0)
    throw ConfigError(cfg.where(robots) + ": robots must be a non-empty list");
  for (std::size_t i = 0; i < robots.size(); ++i) {
    out.push_back(parseRobot(cfg, robots[i], i, grabber_optional));
    for (std::size_t j = 0; j < i; ++j)
      if (out[j].id == out[i].id)
        throw ConfigError(cfg.where(robots[i]) + ": robot id " + std::to_string(out[i].id) +
                          " is used twice");
  }
  return out;
}

/// With `simulate:`, the scene's robots: every robot of the scene when `robots:` is absent, and
/// each listed robot without a grabber must be one of them.
void addSimulatedRobots(const Config& cfg, const YAML::Node& root, const YAML::Node& robots,
                        PipelineSpec& spec) {
#if MAPFUSE_HAVE_SIM
  (void)root;
  const sim::Scene scene = sim::loadScene(spec.simulate.scene, spec.simulate.sets);
  std::vector<std::string> names;
  for (const auto& r : scene.robots) names.push_back(r.params.name);
  if (spec.robots.empty())
    for (std::size_t i = 0; i < names.size(); ++i) {
      RobotSpec r;
      r.id = static_cast<int>(i) + 1;
      r.name = names[i];
      spec.robots.push_back(r);
    }
  for (std::size_t i = 0; i < spec.robots.size(); ++i)
    if (spec.robots[i].grabber.type.empty() &&
        std::find(names.begin(), names.end(), spec.robots[i].name) == names.end())
      throw ConfigError(cfg.where(robots[i]) + ": robot '" + spec.robots[i].name +
                        "' has no grabber and is not a robot of the scene (" + joinNames(names) +
                        ")");
#else
  (void)robots;
  (void)spec;
  throw UnavailableError(cfg.where(root["simulate"]) +
                         ": this build has no simulator (the sim module is not built)");
#endif
}

PoseSource parsePoses(const Config& cfg, const YAML::Node& node) {
  if (!node) return PipelineSpec{}.poses;
  const std::string name = node.as<std::string>();
  std::vector<std::string> names;
  for (const auto& [n, v] : kPoseSources) {
    names.emplace_back(n);
    if (name == n) return v;
  }
  throw ConfigError(cfg.where(node) + ": unknown pose source '" + name +
                    "'; valid: " + joinNames(names));
}

PipelineSpec parsePipelineChecked(const Config& cfg, PluginRegistry& registry) {
  const YAML::Node& root = cfg.root();
  checkKeys(cfg, root,
            {"name", "description", "plugins", "robots", "poses", "slam", "mapper", "outputs",
             "detector", "links", "codec", "fusion", "simulate", "playback"},
            "the pipeline");
  PipelineSpec spec;
  spec.name = root["name"] ? root["name"].as<std::string>() : fs::path(cfg.file()).stem().string();
  spec.plugins = loadPlugins(cfg, root["plugins"], registry);
  spec.simulate = parseSimulate(cfg, root["simulate"]);
  const YAML::Node robots =
      spec.simulate.enabled() ? root["robots"] : require(cfg, root, "robots", "the pipeline");
  spec.robots = parseRobots(cfg, robots, spec.simulate.enabled());
  if (spec.simulate.enabled()) addSimulatedRobots(cfg, root, robots, spec);
  spec.poses = parsePoses(cfg, root["poses"]);
  if (spec.poses == PoseSource::kSlam)
    spec.slam = parseSlam(cfg, root["slam"]);
  else if (root["slam"])
    throw ConfigError(cfg.where(root["slam"]) + ": a slam section needs `poses: slam`");
  if (robots)
    for (std::size_t i = 0; i < robots.size(); ++i) {
      if (robots[i]["slam"] && spec.poses != PoseSource::kSlam)
        throw ConfigError(cfg.where(robots[i]["slam"]) +
                          ": a robot's slam overrides need "
                          "`poses: slam`");
      spec.robots[i].slam = parseSlamOverrides(cfg, robots[i]["slam"], spec.slam,
                                               "robots[" + std::to_string(i) + "].slam");
    }
  for (auto& r : spec.robots)  // robots of the simulated scene have no YAML of their own
    if (r.slam.graph.type.empty()) r.slam = spec.slam;
  if (root["detector"]) spec.detector = parseStageSpec(cfg, root["detector"], "detector");
  if (root["links"]) spec.links = root["links"];
  if (root["codec"]) spec.codec = root["codec"];
  spec.fusion = parseFusion(cfg, root["fusion"]);
  if (root["playback"]) spec.playback = root["playback"];
  parseParams<PlaybackParams>(cfg, spec.playback, "playback");
  if (spec.fusion.enabled() && spec.poses != PoseSource::kSlam)
    throw ConfigError(cfg.where(root["fusion"]) +
                      ": fusion needs `poses: slam` (each robot's "
                      "own pose graph)");
  for (const char* key : {"detector", "links", "codec"})
    if (root[key] && !spec.fusion.enabled())
      throw ConfigError(cfg.where(root[key]) + ": `" + key +
                        "` is used by multi-robot pipelines only; add a `fusion:` section");
  spec.mapper = parseStageSpec(cfg, require(cfg, root, "mapper", "the pipeline"), "mapper");
  spec.outputs = parseOutputs(cfg, root["outputs"]);
  return spec;
}
}  // namespace

std::unique_ptr<GraphBuilder> createSlam(const Config& cfg, PluginRegistry& registry,
                                         const SlamSpec& slam, int robot_id) {
  auto builder = registry.of<GraphBuilder>().create(cfg, slam.graph);
  builder->setStages(registry.of<KeypointRegistration>().create(cfg, slam.keypoints),
                     registry.of<Refiner>().create(cfg, slam.refiner),
                     registry.of<graph::Optimizer>().create(cfg, slam.optimizer));
  builder->setRobotId(robot_id);
  return builder;
}

std::unique_ptr<GraphBuilder> createSlam(const Config& cfg, PluginRegistry& registry,
                                         const RobotSpec& robot) {
  return createSlam(cfg, registry, robot.slam, robot.id);
}

#if !MAPFUSE_HAVE_FUSION
void validateMultiRobot(const Config& cfg, PluginRegistry&, const PipelineSpec&) {
  throw UnavailableError(cfg.file() + ": this build has no fusion module");
}
#endif

void validatePipeline(const Config& cfg, PluginRegistry& registry) {
  const PipelineSpec spec = parsePipeline(cfg, registry);
  registry.of<Mapper>().create(cfg, spec.mapper);
  if (!spec.outputs.map.type.empty()) registry.of<Exporter>().create(cfg, spec.outputs.map);
  if (spec.poses == PoseSource::kSlam)
    for (const auto& r : spec.robots) createSlam(cfg, registry, r);
  for (const auto& r : spec.robots)
    if (!r.grabber.type.empty()) registry.of<Grabber>().create(cfg, r.grabber);
  if (spec.fusion.enabled()) validateMultiRobot(cfg, registry, spec);
}

}  // namespace mapfuse