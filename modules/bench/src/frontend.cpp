#include "mapfuse/bench/frontend.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/format.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/eval/trajectory_eval.hpp"
#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/graph/graph_builder.hpp"
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/pipeline/pipeline.hpp"
#include "mapfuse/pipeline/reports.hpp"
#include "mapfuse/registration/builtins.hpp"
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
#include "mapfuse/bench/keyframe_graph_open3d.hpp"
#endif

namespace mapfuse::bench {
namespace {

/// "orb" or "{type: orb, params: {...}}" -> a YAML stage node.
std::string stageYaml(const std::string& text) {
  return !text.empty() && text.front() == '{' ? text : "{type: " + text + "}";
}

template <class I>
std::unique_ptr<I> makeStage(const PluginRegistry& registry, const std::string& text,
                             const std::string& what) {
  const Config cfg = Config::fromString(stageYaml(text), "--" + what);
  return registry.of<I>().create(cfg, parseStageSpec(cfg, cfg.root(), what));
}

/// The frames and the SLAM stack under test.
struct FrontendStack {
  std::unique_ptr<Grabber> grabber;
  std::unique_ptr<GraphBuilder> builder;
  std::string source;                 ///< the pipeline or the sequence
  double refiner_max_depth_m = -1.0;  ///< the refiner's max_depth_m when the pipeline gives it
};

/// The same stack as `mapfuse run` (the keys and overrides of the pipeline's robot 1).
FrontendStack stackFromPipeline(const FrontendBenchOptions& o, PluginRegistry& registry) {
  const Config cfg = Config::load(o.pipeline);
  const PipelineSpec spec = parsePipeline(cfg, registry);
  if (spec.robots.empty() || spec.robots[0].grabber.type.empty())
    throw ConfigError(o.pipeline + ": needs robots[0].grabber");
  if (spec.poses != PoseSource::kSlam)
    throw ConfigError(o.pipeline + ": the frontend benchmark needs `poses: slam`");
  const RobotSpec& robot = spec.robots[0];
  FrontendStack s;
  s.grabber = registry.of<Grabber>().create(cfg, robot.grabber);
  s.builder = createSlam(cfg, registry, robot);
  const YAML::Node& refiner = robot.slam.refiner.params;
  if (refiner && refiner.IsMap() && refiner["max_depth_m"])
    s.refiner_max_depth_m = refiner["max_depth_m"].as<double>();
  s.source = o.pipeline;
  return s;
}

/// A 7-Scenes sequence and the stages named on the command line.
FrontendStack stackFromFlags(const FrontendBenchOptions& o, const PluginRegistry& registry) {
  if (o.sequence.empty())
    throw ConfigError("give --sequence DIR (a 7-Scenes folder) or --pipeline");
  nlohmann::json params = {
      {"path", o.sequence}, {"first", o.first}, {"last", o.first + o.frames - 1}};
  FrontendStack s;
  s.grabber = makeStage<Grabber>(registry, "{type: seven_scenes, params: " + params.dump() + "}",
                                 "grabber");
  s.builder = makeStage<GraphBuilder>(registry, o.builder, "builder");
  s.builder->setStages(makeStage<KeypointRegistration>(registry, o.keypoints, "keypoints"),
                       makeStage<Refiner>(registry, o.refiner, "refiner"),
                       makeStage<graph::Optimizer>(registry, o.optimizer, "optimizer"));
  s.source = o.sequence;
  return s;
}

/// Open3D's frame-to-frame odometry on the same frames (nothing when Open3D was not found).
class Open3dSide {
 public:
  Open3dSide(bool enabled, int threads, double depth_max_m)
      : enabled_(enabled), threads_(threads), depth_max_m_(depth_max_m) {}

  void add(const Frame& frame) {
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
    if (!enabled_ || frame.color.empty() || frame.depth.empty()) return;
    const Intrinsics& K = frame.intrinsics;
    if (!odometry_)
      odometry_ = std::make_unique<bench::Open3dRgbdOdometry>(frame.depth.width(),
                                                              frame.depth.height(), K.fx, K.fy,
                                                              K.cx, K.cy, depth_max_m_, threads_);
    const bench::Open3dOdometryStep step = odometry_->add(frame.color.data(), frame.depth.data());
    times["convert"].add(step.convert_ms);
    if (trajectory.empty()) {
      pose_ = Eigen::Isometry3d::Identity();
    } else {
      times["odometry"].add(step.odometry_ms);
      times["odometry_cpu"].add(step.odometry_cpu_ms);
      if (!step.success) ++failures;
      pose_ = pose_ * Eigen::Isometry3d(step.T_previous_current);
    }
    trajectory.push_back({frame.timestamp_s, pose_});
#else
    (void)frame;
    (void)enabled_;
    (void)threads_;
    (void)depth_max_m_;
#endif
  }

  StageTimes times;
  Trajectory trajectory;
  std::size_t failures = 0;

 private:
  bool enabled_;
  int threads_;
  double depth_max_m_;
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
  std::unique_ptr<bench::Open3dRgbdOdometry> odometry_;
  Eigen::Isometry3d pose_ = Eigen::Isometry3d::Identity();
#endif
};

/// What one run of the benchmark measured.
struct FrontendRun {
  int frames = 0;
  double run_s = 0, builder_ms = 0, finish_ms = 0, finish_cpu_ms = 0;
  StageTimes times;  ///< mapfuse's stages; frame_cpu is the process's CPU time
  std::map<std::string, std::size_t> statuses;
  Trajectory gt, est;
  SlamStats stats;
};

FrontendRun runFrames(const FrontendBenchOptions& o, FrontendStack& stack, Open3dSide& open3d) {
  FrontendRun run;
  const auto run_start = std::chrono::steady_clock::now();
  while (run.frames < o.frames) {
    const auto grab_start = std::chrono::steady_clock::now();
    GrabResult g = stack.grabber->grab();
    const double grab_ms = msSince(grab_start);
    if (g.status == GrabResult::Status::kEnd) break;
    if (g.status != GrabResult::Status::kOk) continue;
    run.times["decode"].add(grab_ms);
    const Frame& frame = g.frame;
    if (frame.T_world_camera_gt) run.gt.push_back({frame.timestamp_s, *frame.T_world_camera_gt});

    const double cpu0 = processCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    const TrackResult r = stack.builder->addFrame(frame);
    run.builder_ms += msSince(t0);
    run.times["frame_cpu"].add(processCpuMs() - cpu0);
    ++run.statuses[toString(r.status)];
    open3d.add(frame);
    ++run.frames;
    if (o.progress_every > 0 && run.frames % o.progress_every == 0)
      std::fprintf(
          stderr,
          "frame %d: mapfuse frame_cpu median %.1f ms, open3d odometry_cpu median %.1f ms\n",
          run.frames, run.times["frame_cpu"].median(),
          open3d.times.all().count("odometry_cpu") ? open3d.times["odometry_cpu"].median() : 0.0);
  }
  const double cpu0 = processCpuMs();
  const auto t0 = std::chrono::steady_clock::now();
  stack.builder->finish();
  run.finish_ms = msSince(t0);
  run.finish_cpu_ms = processCpuMs() - cpu0;
  run.run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
  run.stats = stack.builder->stats();
  // The builder's own frame_cpu is the calling thread's CPU time; the bench keeps the process's.
  for (const auto& [name, t] : run.stats.times.all())
    if (name != "frame_cpu") run.times[name] = t;
  run.est = stack.builder->trajectory();
  return run;
}

nlohmann::json ateJson(const Trajectory& gt, const Trajectory& est) {
  if (gt.size() < 3 || est.size() < 3) return nullptr;
  const eval::AteResult a = eval::computeAte(gt, est);
  return {{"rmse_m", a.translation_m.rmse}, {"max_m", a.translation_m.max}, {"matched", a.matched}};
}

nlohmann::json reportJson(const FrontendBenchOptions& o, const FrontendStack& stack,
                          const FrontendRun& run, Open3dSide& open3d, double open3d_depth_max_m) {
  nlohmann::json j;
  j["source"] = stack.source;
  j["frames"] = run.frames;
  j["run_s"] = run.run_s;
  j["builder_s"] = (run.builder_ms + run.finish_ms) / 1e3;
  j["finish_ms"] = run.finish_ms;
  j["finish_cpu_ms"] = run.finish_cpu_ms;
  j["statuses"] = run.statuses;
  j["settings"] = {{"open3d_threads", o.open3d_threads},
                   {"open3d_depth_max_m", open3d_depth_max_m},
                   {"fixed_malloc_thresholds", o.fixed_malloc}};
  j["slam"] = slamReport(run.stats);  // the same section as report.json's robots[].slam
  j["mapfuse_ms"] = eval::timingToJson(run.times);
  j["ate"]["mapfuse"] = ateJson(run.gt, run.est);
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
  if (!open3d.times.all().empty()) j["open3d_ms"] = eval::timingToJson(open3d.times);
  j["ate"]["open3d"] = ateJson(run.gt, open3d.trajectory);
  j["open3d_failures"] = open3d.failures;
  StageTimes times = run.times;
  if (times.all().count("frontend") && open3d.times.all().count("odometry"))
    j["ratio_open3d_over_mapfuse_frontend"] =
        open3d.times["odometry"].median() / std::max(1e-9, times["frontend"].median());
  if (times.all().count("frame_cpu") && open3d.times.all().count("odometry_cpu"))
    j["ratio_open3d_over_mapfuse_cpu"] =
        open3d.times["odometry_cpu"].median() / std::max(1e-9, times["frame_cpu"].median());
#else
  (void)open3d;
  j["open3d"] = "not built (Open3D not found)";
#endif
  return j;
}

std::string table(const FrontendBenchOptions& o, const FrontendRun& run, const Open3dSide& open3d,
                  const nlohmann::json& j, double open3d_depth_max_m) {
  std::string t = strf("frontend benchmark: %d frames of %s\n", run.frames,
                       j["source"].get<std::string>().c_str());
  t += strf("%-14s %10s %10s %12s\n", "stage", "median ms", "p95 ms", "total s");
  const char* order[] = {"decode", "features",     "matching",   "ransac",   "refine", "frontend",
                         "graph",  "loop_closure", "relocalise", "optimize", "frame",  "frame_cpu"};
  for (const char* name : order) {
    if (!run.times.all().count(name)) continue;
    const TimingStats& s = run.times.all().at(name);
    t += strf("mapfuse %-6s %10.2f %10.2f %12.2f\n", name, s.median(), s.percentile(95.0),
              s.total() / 1e3);
  }
  for (const auto& [name, s] : open3d.times.all())
    t += strf("open3d %-7s %10.2f %10.2f %12.2f\n", name.c_str(), s.median(), s.percentile(95.0),
              s.total() / 1e3);
  if (j.contains("ratio_open3d_over_mapfuse_frontend"))
    t += strf("ratio open3d odometry / mapfuse frontend (median, wall): %.2f\n",
              j["ratio_open3d_over_mapfuse_frontend"].get<double>());
  if (j.contains("ratio_open3d_over_mapfuse_cpu"))
    t += strf("ratio open3d odometry_cpu / mapfuse frame_cpu (median): %.2f\n",
              j["ratio_open3d_over_mapfuse_cpu"].get<double>());
  if (o.open3d)
    t += strf("open3d: %d thread(s), depth cut-off %.2f m, fixed malloc thresholds %s\n",
              o.open3d_threads, open3d_depth_max_m, o.fixed_malloc ? "on" : "off");
  const SlamStats& s = run.stats;
  t += strf(
      "keyframes %zu, loops %zu/%zu accepted (%zu removed), dense edges %zu/%zu accepted (%zu "
      "removed), tracking failures %zu, relocalised %zu, lost %zu, skipped %zu, optimizations "
      "%zu\n",
      s.keyframes, s.loop_closures_accepted, s.loop_closures_proposed, s.loop_closures_removed,
      s.dense_edges_accepted, s.dense_edges_proposed, s.dense_edges_removed, s.tracking_failures,
      s.relocalisations, s.lost, s.skipped, s.optimizations);
  t += strf("whole run %.2f s (builder %.2f s incl. finish %.0f ms)\n", run.run_s,
            (run.builder_ms + run.finish_ms) / 1e3, run.finish_ms);
  for (const auto& [engine, a] : j["ate"].items())
    if (!a.is_null())
      t += strf("ATE %-8s rmse %.4f m (max %.4f m, %zu poses)\n", engine.c_str(),
                a["rmse_m"].get<double>(), a["max_m"].get<double>(),
                a["matched"].get<std::size_t>());
  return t;
}

/// --out: both trajectories (TUM) and the JSON report.
void writeOutputs(const std::string& out, const FrontendRun& run, const Open3dSide& open3d,
                  const nlohmann::json& j) {
  const std::filesystem::path dir(out);
  std::filesystem::create_directories(dir);
  io::writeTumTrajectory(run.est, (dir / "trajectory_mapfuse.txt").string());
  if (!open3d.trajectory.empty())
    io::writeTumTrajectory(open3d.trajectory, (dir / "trajectory_open3d.txt").string());
  writeFileAtomically((dir / "bench_frontend.json").string(), j.dump(2) + "\n");
}

BenchReport runWith(const FrontendBenchOptions& o, PluginRegistry& registry) {
  if (o.frames < 2) throw ConfigError("--frames must be at least 2");
  FrontendStack stack =
      o.pipeline.empty() ? stackFromFlags(o, registry) : stackFromPipeline(o, registry);
  const double open3d_depth_max_m = o.open3d_depth_max_m > 0.0        ? o.open3d_depth_max_m
                                    : stack.refiner_max_depth_m > 0.0 ? stack.refiner_max_depth_m
                                                                      : 4.0;  // Open3D's default
#if defined(__GLIBC__)
  // Fixed glibc thresholds: with the dynamic ones, Open3D's large per-iteration images move
  // them, after which every large buffer of either engine is mmap'ed and page-faulted anew on
  // each call (docs/slam.md). The same setting for both engines.
  if (o.fixed_malloc) {
    mallopt(M_MMAP_THRESHOLD, 64 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
  }
#endif
  Open3dSide open3d(o.open3d, o.open3d_threads, open3d_depth_max_m);
  const FrontendRun run = runFrames(o, stack, open3d);
  const nlohmann::json j = reportJson(o, stack, run, open3d, open3d_depth_max_m);
  if (!o.out.empty()) writeOutputs(o.out, run, open3d, j);
  return {j, table(o, run, open3d, j, open3d_depth_max_m)};
}

}  // namespace

BenchReport runFrontendBench(const FrontendBenchOptions& o, PluginRegistry& program_registry) {
  // The program's registry when it has the stages, else the built-ins of the modules used.
  if (program_registry.of<GraphBuilder>().has("keyframe_graph") &&
      program_registry.of<Grabber>().has("seven_scenes"))
    return runWith(o, program_registry);
  PluginRegistry registry;
  io::registerBuiltins(registry);
  registration::registerBuiltins(registry);
  graph::registerBuiltins(registry);
  return runWith(o, registry);
}

}  // namespace mapfuse::bench
