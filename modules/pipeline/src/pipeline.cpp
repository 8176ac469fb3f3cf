// The pipeline runner. runPipeline() reads like the method (paper §III.A, Fig. 1): frames from
// each robot's grabber, a pose for each frame (the dataset's, or the robot's own SLAM), the
// frames fused into one map at those poses, then the outputs.
#include "mapfuse/pipeline/pipeline.hpp"

#include <chrono>
#include <filesystem>
#include <optional>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/params.hpp"
#include "mapfuse/core/progress.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/eval/trajectory_eval.hpp"
#include "mapfuse/graph/graph_builder.hpp"
#include "mapfuse/io/exporter.hpp"
#include "mapfuse/io/g2o.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/mapping/mapper.hpp"
#include "mapfuse/pipeline/ate_plot.hpp"
#include "mapfuse/pipeline/frame_queue.hpp"
#include "mapfuse/pipeline/output_writer.hpp"
#include "mapfuse/pipeline/provenance.hpp"
#include "mapfuse/pipeline/reports.hpp"
#if MAPFUSE_HAVE_FUSION
#include "mapfuse/pipeline/multi_robot.hpp"
#endif
#include "map_scene.hpp"
#include "mapfuse/render/snapshot.hpp"

namespace mapfuse {
namespace fs = std::filesystem;

namespace {

struct RobotRun {
  RobotSpec spec;
  std::unique_ptr<Grabber> grabber;
  std::unique_ptr<GraphBuilder> slam;  ///< set when poses come from SLAM
  /// Accuracy against the dataset's poses (SE(3) alignment, as TUM's tools), when it has them;
  /// ate_error says why not when both trajectories exist but cannot be compared.
  std::optional<eval::AteResult> ate;
  std::string ate_error;
  Trajectory trajectory;    ///< estimated (or replayed) camera poses
  Trajectory ground_truth;  ///< dataset poses where known
  std::size_t frames_read = 0;
  std::map<std::string, std::size_t> skipped;  ///< reason -> count
  std::size_t dropped = 0;
};

/// Replay: the frame is mapped at its dataset pose right away.
void replayFrame(RobotRun& robot, const Frame& frame, Mapper& mapper) {
  if (!frame.T_world_camera_gt) {
    ++robot.skipped["no ground-truth pose"];
    return;
  }
  if (!isValidPose(*frame.T_world_camera_gt, 1e-4)) {
    ++robot.skipped["invalid pose (NaN or not a rotation)"];
    return;
  }
  mapper.integrate(frame, *frame.T_world_camera_gt);
  robot.trajectory.push_back({frame.timestamp_s, *frame.T_world_camera_gt});
}

/// SLAM: the frame is tracked; it is mapped later, as a keyframe at its optimized pose.
void trackFrame(RobotRun& robot, const Frame& frame) {
  const TrackResult t = robot.slam->addFrame(frame);
  if (!t.hasPose()) ++robot.skipped[std::string(toString(t.status)) + ": " + t.reason];
}

/// After the last frame: final optimization, every keyframe into the map at its optimized pose
/// (the depth images are re-projected, as the paper's server does).
void finishSlam(RobotRun& robot, Mapper& mapper) {
  robot.slam->finish();
  robot.trajectory = robot.slam->trajectory();
  const PoseGraph& graph = robot.slam->graph();
  for (const Keyframe& kf : robot.slam->keyframes())
    mapper.integrate(kf.frame, graph.node({robot.spec.id, kf.index}).T_world_node);
}

void runRobot(RobotRun& robot, Mapper& mapper, const PlaybackParams& playback, bool progress_bar) {
  logger().info("{}: {}", robot.spec.name, robot.grabber->describe());
  Progress progress(robot.spec.name, robot.grabber->size().value_or(0),
                    progress_bar && Progress::stderrIsTerminal());
  FrameQueue frames(*robot.grabber, 8, playback);
  for (GrabResult g = frames.pop(); g.status != GrabResult::Status::kEnd; g = frames.pop()) {
    progress.tick();
    if (g.status == GrabResult::Status::kSkipped) {
      ++robot.skipped[g.reason.empty() ? "skipped by the grabber" : g.reason];
      continue;
    }
    ++robot.frames_read;
    if (g.frame.T_world_camera_gt)
      robot.ground_truth.push_back({g.frame.timestamp_s, *g.frame.T_world_camera_gt});
    if (robot.slam)
      trackFrame(robot, g.frame);
    else
      replayFrame(robot, g.frame, mapper);
  }
  robot.dropped = frames.dropped();
  progress.finish();
  if (robot.slam) finishSlam(robot, mapper);
  if (robot.ground_truth.size() >= 3 && robot.trajectory.size() >= 3) {
    try {
      robot.ate = eval::computeAte(robot.ground_truth, robot.trajectory);
    } catch (const InputError& e) {
      robot.ate_error = e.what();
    }
  }
}

nlohmann::json robotReport(const RobotRun& r) {
  nlohmann::json j;
  j["id"] = r.spec.id;
  j["name"] = r.spec.name;
  j["source"] = r.grabber->describe();
  j["frames_read"] = r.frames_read;
  j["frames_with_pose"] = r.trajectory.size();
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
  if (r.slam) j["slam"] = slamReport(r.slam->stats());
  if (r.ate)
    j["ate"] = *r.ate;
  else if (!r.ate_error.empty())
    j["ate"] = {{"error", r.ate_error}};
  return j;
}

/// Per robot: its trajectory, keyframe poses and graph (SLAM); returns the snapshot overlays.
std::vector<render::TrajectoryOverlay> writeRobotOutputs(const PipelineSpec& spec,
                                                         const std::vector<RobotRun>& robots,
                                                         OutputWriter& out) {
  std::vector<render::TrajectoryOverlay> overlays;
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const RobotRun& robot = robots[i];
    const std::string& name = robot.spec.name;
    if (spec.outputs.trajectories)
      out.write("trajectory_" + name, "trajectory_" + name + ".txt",
                [&](const std::string& p) { io::writeTumTrajectory(robot.trajectory, p); });
    if (spec.outputs.trajectories && !robot.ground_truth.empty())
      out.write("groundtruth_" + name, "groundtruth_" + name + ".txt",
                [&](const std::string& p) { io::writeTumTrajectory(robot.ground_truth, p); });
    if (robot.slam && robot.ate)
      out.write("ate_plot_" + name, "ate_" + name + ".png", [&](const std::string& p) {
        writeAtePlot(robot.ground_truth, robot.trajectory, {}, *robot.ate, name, p);
      });
    if (robot.slam) {
      Trajectory keyframes;
      const PoseGraph& graph = robot.slam->graph();
      for (const Keyframe& kf : robot.slam->keyframes())
        keyframes.push_back(
            {kf.frame.timestamp_s, graph.node({robot.spec.id, kf.index}).T_world_node});
      out.write("keyframes_" + name, "keyframes_" + name + ".txt",
                [&](const std::string& p) { io::writeTumTrajectory(keyframes, p); });
      out.write("graph_" + name, "graph_" + name + ".g2o",
                [&](const std::string& p) { io::writeG2o(graph, p); });
    }
    render::TrajectoryOverlay est;
    est.poses = robot.trajectory;
    est.color = render::trajectoryColor(static_cast<int>(i), false);
    est.label = name;
    overlays.push_back(std::move(est));
    if (robot.slam && robot.ate) {
      // The estimate lives in the robot's own frame; draw the ground truth there, through the
      // same SE(3) alignment the ATE uses.
      render::TrajectoryOverlay gt;
      const Eigen::Isometry3d T_est_gt = robot.ate->transform.T_gt_est.inverse();
      for (const StampedPose& p : robot.ground_truth)
        gt.poses.push_back({p.timestamp_s, T_est_gt * p.T_world_camera});
      gt.color = render::trajectoryColor(static_cast<int>(i), true);
      gt.label = name + " ground truth";
      overlays.push_back(std::move(gt));
    }
  }
  return overlays;
}

/// Every robot's stages, built before the first frame is read so that a wrong parameter costs
/// nothing; grabbers last, since they open their sources.
std::vector<RobotRun> createRobots(const Config& cfg, PluginRegistry& registry,
                                   const PipelineSpec& spec) {
  std::vector<RobotRun> robots;
  for (const auto& r : spec.robots) {
    RobotRun run;
    run.spec = r;
    if (spec.poses == PoseSource::kSlam) run.slam = createSlam(cfg, registry, spec.slam, r.id);
    run.grabber = registry.of<Grabber>().create(cfg, r.grabber);
    run.grabber->setRobotId(r.id);
    robots.push_back(std::move(run));
  }
  return robots;
}

/// A run that mapped nothing writes nothing, and says why.
void requireMappedFrames(const std::vector<RobotRun>& robots) {
  std::size_t with_pose = 0;
  for (const auto& robot : robots) with_pose += robot.trajectory.size();
  if (with_pose > 0) return;
  std::string why;
  for (const auto& robot : robots)
    for (const auto& [reason, n] : robot.skipped)
      why += (why.empty() ? "" : ", ") + std::to_string(n) + " " + reason;
  throw InputError("no frame could be mapped (" + (why.empty() ? "the sequence is empty" : why) +
                   "); nothing was written");
}

/// The map (exporter and the mapper's native formats), per-robot files, then the snapshots.
void writeOutputs(const PipelineSpec& spec, const std::vector<RobotRun>& robots, Mapper& mapper,
                  const PointCloudRGB& map, Exporter* exporter, OutputWriter& out) {
  if (exporter)
    out.write("map", spec.outputs.map_file, [&](const std::string& p) { exporter->write(map, p); });
  for (const std::string& ext : mapper.nativeFormats()) {  // map.ot, map.bt, map_mesh.ply
    const bool mesh = ext == ".ply";
    out.write(mesh ? "mesh" : "octomap" + ext, mesh ? "map_mesh.ply" : "map" + ext,
              [&](const std::string& p) { mapper.exportNative(p); });
  }
  const std::vector<render::TrajectoryOverlay> overlays = writeRobotOutputs(spec, robots, out);
  for (const auto& view : spec.outputs.snapshots) {
    render::SnapshotOptions so;
    so.view = render::parseView(view);
    so.width_px = spec.outputs.snapshot_width;
    so.height_px = spec.outputs.snapshot_height;
    out.write("snapshot_" + view, view + ".png", [&](const std::string& p) {
      render::renderSnapshot(snapshotSceneOf(mapper, map), overlays, so, p);
    });
  }
}

nlohmann::json mapReport(const PipelineSpec& spec, const Mapper& mapper, const PointCloudRGB& map) {
  const MapStats stats = mapper.stats();
  nlohmann::json j = {{"type", spec.mapper.type},
                      {"points", map.size()},
                      {"cells", stats.cells},
                      {"frames_integrated", stats.frames_integrated},
                      {"points_inserted", stats.points_inserted},
                      {"memory_bytes", stats.memory_bytes}};
  if (!map.empty()) {
    const auto [lo, hi] = map.bounds();
    j["bounds_min_m"] = {lo.x(), lo.y(), lo.z()};
    j["bounds_max_m"] = {hi.x(), hi.y(), hi.z()};
  }
  return j;
}

/// Every stage's timing: the mapper's, each grabber's and each robot's SLAM.
nlohmann::json timingReport(const std::vector<RobotRun>& robots, const Mapper& mapper) {
  nlohmann::json timing = eval::timingToJson(mapper.times());
  for (const auto& robot : robots) {
    for (const auto& [stage, stage_stats] : robot.grabber->times().all())
      timing[stage] = eval::timingToJson(stage_stats);
    if (robot.slam) {
      const SlamStats slam_stats = robot.slam->stats();  // a value: keep it alive for the loop
      for (const auto& [stage, stage_stats] : slam_stats.times.all())
        timing[stage] = eval::timingToJson(stage_stats);
    }
  }
  return timing;
}

/// report.json: every figure a user would check (wall_time_s is added by the caller).
nlohmann::json runReport(const Config& cfg, PluginRegistry& registry, const RunOptions& options,
                         const PipelineSpec& spec, const std::vector<RobotRun>& robots,
                         const Mapper& mapper, const PointCloudRGB& map) {
  nlohmann::json report;
  report["pipeline"] = spec.name;
  report["config_file"] = cfg.file();
  report["provenance"] = runProvenance(cfg, registry, options.overrides);
  report["poses"] = spec.poses == PoseSource::kSlam ? "slam" : "ground_truth";
  std::size_t frames_read = 0, frames_skipped = 0;
  for (const auto& robot : robots) {
    report["robots"].push_back(robotReport(robot));
    frames_read += robot.frames_read;
    for (const auto& kv : robot.skipped) frames_skipped += kv.second;
  }
  report["frames_read"] = frames_read;
  report["frames_skipped"] = frames_skipped;
  report["map"] = mapReport(spec, mapper, map);
  report["timing_ms"] = timingReport(robots, mapper);
  report["memory"] = eval::peakMemoryJson();
  return report;
}

}  // namespace

RunSummary runPipeline(const Config& cfg, PluginRegistry& registry, const RunOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  const PipelineSpec spec = parsePipeline(cfg, registry);
  if (spec.fusion.enabled()) {
#if MAPFUSE_HAVE_FUSION
    return runMultiRobot(cfg, registry, spec, options);
#else
    throw UnavailableError(cfg.file() + ": this build has no fusion module");
#endif
  }

  std::unique_ptr<Mapper> mapper = registry.of<Mapper>().create(cfg, spec.mapper);
  std::unique_ptr<Exporter> exporter;
  if (!spec.outputs.map.type.empty())
    exporter = registry.of<Exporter>().create(cfg, spec.outputs.map);
  std::vector<RobotRun> robots = createRobots(cfg, registry, spec);
  if (!spec.outputs.snapshots.empty()) {
    const std::string why = render::offscreenUnavailableReason();
    if (!why.empty())
      throw render::NoDisplayError(why + "; or skip the snapshots with --set outputs.snapshots=[]");
  }
  OutputWriter out(options.out_dir);

  // Frames -> poses -> map, robot after robot.
  const auto playback = parseParams<PlaybackParams>(cfg, spec.playback, "playback");
  for (auto& robot : robots) runRobot(robot, *mapper, playback, options.progress);
  requireMappedFrames(robots);

  // Outputs, each on its own (a failing one is listed in report.json) and atomically.
  const PointCloudRGB map = mapper->extractPointCloud();
  writeOutputs(spec, robots, *mapper, map, exporter.get(), out);
  RunSummary summary;
  summary.report = runReport(cfg, registry, options, spec, robots, *mapper, map);
  summary.report["wall_time_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  out.writeReport(summary.report);
  summary.outputs = out.files();
  return summary;
}

}  // namespace mapfuse
