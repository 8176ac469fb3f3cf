// The pipeline runner. runPipeline() reads like the method: frames from each robot's grabber,
// a pose for each frame, the frame fused into the map, then the outputs.
#include "mapfuse/pipeline/pipeline.hpp"

#include <chrono>
#include <filesystem>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/progress.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/io/exporter.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/mapping/mapper.hpp"
#include "mapfuse/pipeline/frame_queue.hpp"
#include "mapfuse/render/snapshot.hpp"

namespace mapfuse {
namespace fs = std::filesystem;

namespace {

const EnumTable<PoseSource> kPoseSources{{"ground_truth", PoseSource::kGroundTruth}};

RobotSpec parseRobot(const Config& cfg, const YAML::Node& node, std::size_t index) {
  const std::string what = "robots[" + std::to_string(index) + "]";
  checkKeys(cfg, node, {"id", "name", "grabber"}, what);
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

struct RobotRun {
  RobotSpec spec;
  std::unique_ptr<Grabber> grabber;
  Trajectory trajectory;    ///< estimated (here: replayed) camera poses
  Trajectory ground_truth;  ///< dataset poses where known
  std::size_t frames_read = 0;
  std::map<std::string, std::size_t> skipped;  ///< reason -> count
  std::size_t dropped = 0;
};

nlohmann::json robotReport(const RobotRun& r) {
  nlohmann::json j;
  j["id"] = r.spec.id;
  j["name"] = r.spec.name;
  j["source"] = r.grabber->describe();
  j["frames_read"] = r.frames_read;
  j["frames_used"] = r.trajectory.size();
  std::size_t skipped = 0;
  nlohmann::json reasons = nlohmann::json::object();
  for (const auto& [reason, n] : r.skipped) {
    reasons[reason] = n;
    skipped += n;
  }
  j["frames_skipped"] = skipped;
  j["skipped_reasons"] = reasons;
  j["frames_dropped_live"] = r.dropped;
  j["timing_ms"] = eval::timingToJson(r.grabber->times());
  return j;
}

/// Pose of one frame according to the pipeline's pose source; empty when it has none.
std::optional<Eigen::Isometry3d> poseOf(const Frame& frame, PoseSource source) {
  switch (source) {
    case PoseSource::kGroundTruth:
      return frame.T_world_camera_gt;
  }
  return std::nullopt;
}

}  // namespace

PipelineSpec parsePipeline(const Config& cfg, PluginRegistry& registry) {
  const YAML::Node& root = cfg.root();
  checkKeys(cfg, root, {"name", "description", "plugins", "robots", "poses", "mapper", "outputs"},
            "the pipeline");
  PipelineSpec spec;
  spec.name = root["name"] ? root["name"].as<std::string>() : fs::path(cfg.file()).stem().string();
  if (root["plugins"]) {
    if (!root["plugins"].IsSequence())
      throw ConfigError(cfg.where(root["plugins"]) + ": plugins must be a list of library paths");
    for (const auto& p : root["plugins"]) {
      spec.plugins.push_back(p.as<std::string>());
      try {
        registry.loadLibrary(spec.plugins.back());
      } catch (const ConfigError& e) {
        throw ConfigError(cfg.where(p) + ": " + e.what());
      }
    }
  }
  const YAML::Node robots = require(cfg, root, "robots", "the pipeline");
  if (!robots.IsSequence() || robots.size() == 0)
    throw ConfigError(cfg.where(robots) + ": robots must be a non-empty list");
  for (std::size_t i = 0; i < robots.size(); ++i) {
    spec.robots.push_back(parseRobot(cfg, robots[i], i));
    for (std::size_t j = 0; j < i; ++j)
      if (spec.robots[j].id == spec.robots[i].id)
        throw ConfigError(cfg.where(robots[i]) + ": robot id " + std::to_string(spec.robots[i].id) +
                          " is used twice");
  }
  if (root["poses"]) {
    const std::string name = root["poses"].as<std::string>();
    bool found = false;
    std::vector<std::string> names;
    for (const auto& [n, v] : kPoseSources) {
      names.emplace_back(n);
      if (name == n) {
        spec.poses = v;
        found = true;
      }
    }
    if (!found)
      throw ConfigError(cfg.where(root["poses"]) + ": unknown pose source '" + name +
                        "'; valid: " + joinNames(names));
  }
  spec.mapper = parseStageSpec(cfg, require(cfg, root, "mapper", "the pipeline"), "mapper");
  spec.outputs = parseOutputs(cfg, root["outputs"]);
  return spec;
}

void validatePipeline(const Config& cfg, PluginRegistry& registry) {
  const PipelineSpec spec = parsePipeline(cfg, registry);
  registry.of<Mapper>().create(cfg, spec.mapper);
  if (!spec.outputs.map.type.empty()) registry.of<Exporter>().create(cfg, spec.outputs.map);
  for (const auto& r : spec.robots) registry.of<Grabber>().create(cfg, r.grabber);
}

RunSummary runPipeline(const Config& cfg, PluginRegistry& registry, const RunOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const PipelineSpec spec = parsePipeline(cfg, registry);

  // Every stage is built before the first frame is read, so a wrong parameter costs nothing;
  // grabbers last, since they open their sources.
  std::unique_ptr<Mapper> mapper = registry.of<Mapper>().create(cfg, spec.mapper);
  std::unique_ptr<Exporter> exporter;
  if (!spec.outputs.map.type.empty())
    exporter = registry.of<Exporter>().create(cfg, spec.outputs.map);
  std::vector<RobotRun> robots;
  for (const auto& r : spec.robots) {
    RobotRun run{r, registry.of<Grabber>().create(cfg, r.grabber), {}, {}, 0, {}, 0};
    run.grabber->setRobotId(r.id);
    robots.push_back(std::move(run));
  }

  if (!spec.outputs.snapshots.empty()) {
    const std::string why = render::offscreenUnavailableReason();
    if (!why.empty())
      throw UnavailableError(why + "; or skip the snapshots with --set outputs.snapshots=[]");
  }

  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (!fs::is_directory(options.out_dir))
    throw IoError("cannot create output folder '" + options.out_dir + "'" +
                  (ec ? ": " + ec.message() : ""));

  // Frames -> poses -> map, robot after robot (replay has no interaction between robots).
  for (auto& robot : robots) {
    logger().info("{}: {}", robot.spec.name, robot.grabber->describe());
    const auto total = robot.grabber->size();
    Progress progress(robot.spec.name, total.value_or(0),
                      options.progress && Progress::stderrIsTerminal());
    FrameQueue frames(*robot.grabber, 8);
    for (GrabResult g = frames.pop(); g.status != GrabResult::Status::kEnd; g = frames.pop()) {
      progress.tick();
      if (g.status == GrabResult::Status::kSkipped) {
        ++robot.skipped[g.reason.empty() ? "skipped by the grabber" : g.reason];
        continue;
      }
      ++robot.frames_read;
      if (g.frame.T_world_camera_gt)
        robot.ground_truth.push_back({g.frame.timestamp_s, *g.frame.T_world_camera_gt});
      const auto pose = poseOf(g.frame, spec.poses);
      if (!pose) {
        ++robot.skipped["no ground-truth pose"];
        continue;
      }
      if (!isValidPose(*pose, 1e-4)) {
        ++robot.skipped["invalid pose (NaN or not a rotation)"];
        continue;
      }
      mapper->integrate(g.frame, *pose);
      robot.trajectory.push_back({g.frame.timestamp_s, *pose});
    }
    robot.dropped = frames.dropped();
    progress.finish();
  }

  std::size_t integrated = 0;
  for (const auto& robot : robots) integrated += robot.trajectory.size();
  if (integrated == 0) {
    std::string why;
    for (const auto& robot : robots)
      for (const auto& [reason, n] : robot.skipped)
        why += (why.empty() ? "" : ", ") + std::to_string(n) + " " + reason;
    throw InputError("no frame could be mapped (" + (why.empty() ? "the sequence is empty" : why) +
                     "); nothing was written");
  }

  // Outputs, each written atomically.
  RunSummary summary;
  const auto outPath = [&](const std::string& name) {
    return (fs::path(options.out_dir) / name).string();
  };
  const PointCloudRGB map = mapper->extractPointCloud();
  if (exporter) {
    const std::string path = outPath(spec.outputs.map_file);
    exporter->write(map, path);
    summary.outputs.push_back(path);
  }
  std::vector<render::TrajectoryOverlay> overlays;
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const RobotRun& robot = robots[i];
    if (spec.outputs.trajectories) {
      const std::string path = outPath("trajectory_" + robot.spec.name + ".txt");
      io::writeTumTrajectory(robot.trajectory, path);
      summary.outputs.push_back(path);
    }
    render::TrajectoryOverlay est;
    est.poses = robot.trajectory;
    est.color = render::trajectoryColor(static_cast<int>(i), false);
    est.label = robot.spec.name;
    overlays.push_back(std::move(est));
  }
  for (const auto& view : spec.outputs.snapshots) {
    render::SnapshotOptions so;
    so.view = render::parseView(view);
    so.width_px = spec.outputs.snapshot_width;
    so.height_px = spec.outputs.snapshot_height;
    const std::string path = outPath(view + ".png");
    render::renderSnapshot(map, overlays, so, path);
    summary.outputs.push_back(path);
  }

  // report.json: every figure a user would check.
  nlohmann::json& report = summary.report;
  report["pipeline"] = spec.name;
  report["config_file"] = cfg.file();
  std::size_t frames_read = 0, frames_skipped = 0;
  for (const auto& robot : robots) {
    report["robots"].push_back(robotReport(robot));
    frames_read += robot.frames_read;
    for (const auto& kv : robot.skipped) frames_skipped += kv.second;
  }
  report["frames_read"] = frames_read;
  report["frames_skipped"] = frames_skipped;
  const MapStats stats = mapper->stats();
  report["map"] = {{"type", spec.mapper.type},
                   {"points", map.size()},
                   {"cells", stats.cells},
                   {"frames_integrated", stats.frames_integrated},
                   {"points_inserted", stats.points_inserted},
                   {"memory_bytes", stats.memory_bytes}};
  if (!map.empty()) {
    const auto [lo, hi] = map.bounds();
    report["map"]["bounds_min_m"] = {lo.x(), lo.y(), lo.z()};
    report["map"]["bounds_max_m"] = {hi.x(), hi.y(), hi.z()};
  }
  nlohmann::json timing = eval::timingToJson(mapper->times());
  for (const auto& robot : robots)
    for (const auto& [stage, stats_] : robot.grabber->times().all())
      timing[stage] = eval::timingToJson(stats_);
  report["timing_ms"] = timing;
  report["memory"] = eval::peakMemoryJson();
  report["wall_time_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const std::string report_path = outPath("report.json");
  summary.outputs.push_back(report_path);
  report["outputs"] = summary.outputs;
  eval::writeJsonAtomically(report_path, report);
  return summary;
}

}  // namespace mapfuse
