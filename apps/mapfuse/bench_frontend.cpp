// `mapfuse bench frontend`: the single-robot SLAM front-end (keypoints -> RANSAC -> refiner ->
// keyframe graph) frame by frame, side by side with Open3D's RGB-D odometry on the same frames,
// with per-stage medians / 95th percentiles, the ratio, and the ATE of both (issue 3 item 7).
//
// What is timed, per frame: decode (the grabber's grab(): read + decode colour and depth),
// features, matching, ransac, refine (incl. the refiner's per-frame preprocessing), frontend
// (their sum), graph (the rest of addFrame but optimization: keyframes, loop closures,
// relocalisation), optimize, and the whole addFrame in wall and process CPU time. Open3D: convert
// (buffers -> RGBDImage) and odometry (ComputeRGBDOdometry against the previous frame), in wall
// and process CPU time (odometry_cpu).
//
// With --pipeline the SLAM stack is built exactly as `mapfuse run` builds it (parsePipeline +
// createSlam: the slam.graph parameters, e.g. the dense pass, are the pipeline's), and Open3D
// gets the same depth intrinsics and the refiner's depth cut-off (docs/slam.md, "Frontend
// benchmark").
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/registration/builtins.hpp"
#if __has_include("mapfuse/graph/keyframe_graph.hpp") && __has_include("mapfuse/io/grabber.hpp")
#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/graph/graph_builder.hpp"
#include "mapfuse/io/builtins.hpp"
#include "mapfuse/io/grabber.hpp"
#define MAPFUSE_BENCH_FRONTEND_AVAILABLE 1
#endif
#if __has_include("mapfuse/pipeline/pipeline.hpp")
#include "mapfuse/pipeline/pipeline.hpp"
#define MAPFUSE_BENCH_FRONTEND_PIPELINE 1
#endif
#if __has_include("mapfuse/io/trajectory_io.hpp")
#include "mapfuse/io/trajectory_io.hpp"
#define MAPFUSE_BENCH_FRONTEND_WRITE 1
#endif
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#if __has_include("mapfuse/eval/trajectory_eval.hpp")
#include "mapfuse/eval/trajectory_eval.hpp"
#define MAPFUSE_BENCH_FRONTEND_ATE 1
#endif
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
#include "mapfuse/bench/keyframe_graph_open3d.hpp"
#endif

namespace mapfuse::cli {
namespace {

struct FrontendOptions {
  std::string pipeline;  ///< YAML with robots[0].grabber and optional slam: {...} stages
  std::string sequence;  ///< 7-Scenes folder (when no pipeline)
  int first = 0;
  int frames = 300;
  std::string keypoints = "{type: orb, params: {max_features: 600}}";
  std::string refiner = "fast_gicp";
  std::string optimizer = "ceres";
  std::string builder = "keyframe_graph";
  bool open3d = true;
  int open3d_threads = 1;
  double open3d_depth_max_m = -1.0;  ///< < 0: the refiner's max_depth_m, else Open3D's 4 m
  bool fixed_malloc = true;
  std::string out;  ///< folder for trajectory_mapfuse.txt / trajectory_open3d.txt ("" = none)
  int progress_every = 0;
  bool json = false;
};

#if defined(MAPFUSE_BENCH_FRONTEND_AVAILABLE)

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

template <class I>
std::unique_ptr<I> makeStage(const PluginRegistry& registry, const Config& cfg,
                             const YAML::Node& node, const std::string& what) {
  return registry.of<I>().create(cfg, parseStageSpec(cfg, node, what));
}

nlohmann::json timingJson(const TimingStats& t) {
  return {{"median_ms", t.median()},
          {"p95_ms", t.percentile(95.0)},
          {"total_ms", t.total()},
          {"count", t.count()}};
}

void runFrontendBench(const FrontendOptions& o, PluginRegistry& registry) {
  if (o.frames < 2) throw ConfigError("--frames must be at least 2");
  // --- stages ---
  std::unique_ptr<Grabber> grabber;
  std::unique_ptr<KeypointRegistration> keypoints;
  std::unique_ptr<Refiner> refiner;
  std::unique_ptr<graph::Optimizer> optimizer;
  std::unique_ptr<GraphBuilder> builder;
  std::string source;
  double refiner_max_depth_m = -1.0;  // the refiner's max_depth_m when the pipeline gives it
  if (!o.pipeline.empty()) {
#if defined(MAPFUSE_BENCH_FRONTEND_PIPELINE)
    // The same stack as `mapfuse run` (the keys and overrides of the pipeline's robot 1).
    const Config cfg = Config::load(o.pipeline);
    const PipelineSpec spec = parsePipeline(cfg, registry);
    if (spec.robots.empty() || spec.robots[0].grabber.type.empty())
      throw ConfigError(o.pipeline + ": needs robots[0].grabber");
    if (spec.poses != PoseSource::kSlam)
      throw ConfigError(o.pipeline + ": the frontend benchmark needs `poses: slam`");
    const RobotSpec& robot = spec.robots[0];
    grabber = registry.of<Grabber>().create(cfg, robot.grabber);
    builder = createSlam(cfg, registry, robot);
    if (robot.slam.refiner.params && robot.slam.refiner.params.IsMap() &&
        robot.slam.refiner.params["max_depth_m"])
      refiner_max_depth_m = robot.slam.refiner.params["max_depth_m"].as<double>();
#else
    throw UnavailableError("mapfuse bench frontend --pipeline needs the pipeline module");
#endif
    source = o.pipeline;
  } else {
    if (o.sequence.empty())
      throw ConfigError("give --sequence DIR (a 7-Scenes folder) or --pipeline");
    nlohmann::json params = {
        {"path", o.sequence}, {"first", o.first}, {"last", o.first + o.frames - 1}};
    grabber = makeStage<Grabber>(registry, "{type: seven_scenes, params: " + params.dump() + "}",
                                 "grabber");
    keypoints = makeStage<KeypointRegistration>(registry, o.keypoints, "keypoints");
    refiner = makeStage<Refiner>(registry, o.refiner, "refiner");
    optimizer = makeStage<graph::Optimizer>(registry, o.optimizer, "optimizer");
    builder = makeStage<GraphBuilder>(registry, o.builder, "builder");
    builder->setStages(std::move(keypoints), std::move(refiner), std::move(optimizer));
    source = o.sequence;
  }
  const double open3d_depth_max_m = o.open3d_depth_max_m > 0.0  ? o.open3d_depth_max_m
                                    : refiner_max_depth_m > 0.0 ? refiner_max_depth_m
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

#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
  std::unique_ptr<bench::Open3dRgbdOdometry> o3d;
  Eigen::Isometry3d o3d_pose = Eigen::Isometry3d::Identity();
  Trajectory o3d_trajectory;
  std::size_t o3d_failures = 0;
#endif
  StageTimes times, o3d_times;
  Trajectory gt;
  std::map<std::string, std::size_t> statuses;
  const auto run_start = std::chrono::steady_clock::now();
  double builder_ms = 0.0;
  int n = 0;
  while (n < o.frames) {
    const auto grab_start = std::chrono::steady_clock::now();
    GrabResult g = grabber->grab();
    const double grab_ms = msSince(grab_start);
    if (g.status == GrabResult::Status::kEnd) break;
    if (g.status != GrabResult::Status::kOk) continue;
    times["decode"].add(grab_ms);
    const Frame& frame = g.frame;
    if (frame.T_world_camera_gt) gt.push_back({frame.timestamp_s, *frame.T_world_camera_gt});

    const double cpu0 = processCpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    const TrackResult r = builder->addFrame(frame);
    const double wall = msSince(t0);
    builder_ms += wall;
    times["frame_cpu"].add(processCpuMs() - cpu0);
    ++statuses[toString(r.status)];

#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
    if (o.open3d && !frame.color.empty() && !frame.depth.empty()) {
      if (!o3d)
        o3d = std::make_unique<bench::Open3dRgbdOdometry>(
            frame.depth.width(), frame.depth.height(), frame.intrinsics.fx, frame.intrinsics.fy,
            frame.intrinsics.cx, frame.intrinsics.cy, open3d_depth_max_m, o.open3d_threads);
      const bench::Open3dOdometryStep step = o3d->add(frame.color.data(), frame.depth.data());
      o3d_times["convert"].add(step.convert_ms);
      if (o3d_trajectory.empty()) {
        o3d_pose = Eigen::Isometry3d::Identity();
      } else {
        o3d_times["odometry"].add(step.odometry_ms);
        o3d_times["odometry_cpu"].add(step.odometry_cpu_ms);
        if (!step.success) ++o3d_failures;
        o3d_pose = o3d_pose * Eigen::Isometry3d(step.T_previous_current);
      }
      o3d_trajectory.push_back({frame.timestamp_s, o3d_pose});
    }
#endif
    ++n;
    if (o.progress_every > 0 && n % o.progress_every == 0)
      std::fprintf(
          stderr,
          "frame %d: mapfuse frame_cpu median %.1f ms, open3d odometry_cpu median %.1f ms\n", n,
          times["frame_cpu"].median(),
          o3d_times.all().count("odometry_cpu") ? o3d_times["odometry_cpu"].median() : 0.0);
  }
  const double cpu0 = processCpuMs();
  const auto t0 = std::chrono::steady_clock::now();
  builder->finish();
  const double finish_ms = msSince(t0);
  const double finish_cpu_ms = processCpuMs() - cpu0;
  const double run_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
  const SlamStats s = builder->stats();
  // The builder's own frame_cpu is the calling thread's CPU time; the bench keeps the process's.
  for (const auto& [name, t] : s.times.all())
    if (name != "frame_cpu") times[name] = t;

  // --- report ---
  nlohmann::json j;
  j["source"] = source;
  j["frames"] = n;
  j["run_s"] = run_s;
  j["builder_s"] = (builder_ms + finish_ms) / 1e3;
  j["finish_ms"] = finish_ms;
  j["finish_cpu_ms"] = finish_cpu_ms;
  j["statuses"] = statuses;
  j["settings"] = {{"open3d_threads", o.open3d_threads},
                   {"open3d_depth_max_m", open3d_depth_max_m},
                   {"fixed_malloc_thresholds", o.fixed_malloc}};
  j["slam"] = {{"keyframes", s.keyframes},
               {"tracked", s.tracked},
               {"loop_closures_proposed", s.loop_closures_proposed},
               {"loop_closures_accepted", s.loop_closures_accepted},
               {"loop_closures_removed", s.loop_closures_removed},
               {"dense_edges_proposed", s.dense_edges_proposed},
               {"dense_edges_accepted", s.dense_edges_accepted},
               {"dense_edges_removed", s.dense_edges_removed},
               {"tracking_failures", s.tracking_failures},
               {"relocalisations", s.relocalisations},
               {"lost", s.lost},
               {"skipped", s.skipped},
               {"optimizations", s.optimizations},
               {"reasons", s.reasons}};
  for (const auto& [name, t] : times.all()) j["mapfuse_ms"][name] = timingJson(t);
  for (const auto& [name, t] : o3d_times.all()) j["open3d_ms"][name] = timingJson(t);
  const Trajectory est = builder->trajectory();
#if defined(MAPFUSE_BENCH_FRONTEND_ATE)
  const auto ate = [&](const Trajectory& e) -> nlohmann::json {
    if (gt.size() < 3 || e.size() < 3) return nullptr;
    const eval::AteResult a = eval::computeAte(gt, e);
    return {
        {"rmse_m", a.translation_m.rmse}, {"max_m", a.translation_m.max}, {"matched", a.matched}};
  };
  j["ate"]["mapfuse"] = ate(est);
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
  j["ate"]["open3d"] = ate(o3d_trajectory);
#endif
#endif
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
  j["open3d_failures"] = o3d_failures;
  if (times.all().count("frontend") && o3d_times.all().count("odometry"))
    j["ratio_open3d_over_mapfuse_frontend"] =
        o3d_times["odometry"].median() / std::max(1e-9, times["frontend"].median());
  if (times.all().count("frame_cpu") && o3d_times.all().count("odometry_cpu"))
    j["ratio_open3d_over_mapfuse_cpu"] =
        o3d_times["odometry_cpu"].median() / std::max(1e-9, times["frame_cpu"].median());
#else
  j["open3d"] = "not built (Open3D not found)";
#endif
  if (!o.out.empty()) {
#if defined(MAPFUSE_BENCH_FRONTEND_WRITE)
    std::filesystem::create_directories(o.out);
    io::writeTumTrajectory(est, (std::filesystem::path(o.out) / "trajectory_mapfuse.txt").string());
#if defined(MAPFUSE_HAVE_OPEN3D_ODOMETRY)
    if (!o3d_trajectory.empty())
      io::writeTumTrajectory(o3d_trajectory,
                             (std::filesystem::path(o.out) / "trajectory_open3d.txt").string());
#endif
    writeFileAtomically((std::filesystem::path(o.out) / "bench_frontend.json").string(),
                        j.dump(2) + "\n");
#else
    throw UnavailableError("--out needs the io module");
#endif
  }
  if (o.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("frontend benchmark: %d frames of %s\n", n, source.c_str());
  std::printf("%-14s %10s %10s %12s\n", "stage", "median ms", "p95 ms", "total s");
  const char* order[] = {"decode", "features",     "matching",   "ransac",   "refine", "frontend",
                         "graph",  "loop_closure", "relocalise", "optimize", "frame",  "frame_cpu"};
  for (const char* name : order) {
    if (!times.all().count(name)) continue;
    const TimingStats& t = times.all().at(name);
    std::printf("mapfuse %-6s %10.2f %10.2f %12.2f\n", name, t.median(), t.percentile(95.0),
                t.total() / 1e3);
  }
  for (const auto& [name, t] : o3d_times.all())
    std::printf("open3d %-7s %10.2f %10.2f %12.2f\n", name.c_str(), t.median(), t.percentile(95.0),
                t.total() / 1e3);
  if (j.contains("ratio_open3d_over_mapfuse_frontend"))
    std::printf("ratio open3d odometry / mapfuse frontend (median, wall): %.2f\n",
                j["ratio_open3d_over_mapfuse_frontend"].get<double>());
  if (j.contains("ratio_open3d_over_mapfuse_cpu"))
    std::printf("ratio open3d odometry_cpu / mapfuse frame_cpu (median): %.2f\n",
                j["ratio_open3d_over_mapfuse_cpu"].get<double>());
  if (o.open3d)
    std::printf("open3d: %d thread(s), depth cut-off %.2f m, fixed malloc thresholds %s\n",
                o.open3d_threads, open3d_depth_max_m, o.fixed_malloc ? "on" : "off");
  std::printf(
      "keyframes %zu, loops %zu/%zu accepted (%zu removed), dense edges %zu/%zu accepted (%zu "
      "removed), tracking failures %zu, relocalised %zu, lost %zu, skipped %zu, optimizations "
      "%zu\n",
      s.keyframes, s.loop_closures_accepted, s.loop_closures_proposed, s.loop_closures_removed,
      s.dense_edges_accepted, s.dense_edges_proposed, s.dense_edges_removed, s.tracking_failures,
      s.relocalisations, s.lost, s.skipped, s.optimizations);
  std::printf("whole run %.2f s (builder %.2f s incl. finish %.0f ms)\n", run_s,
              (builder_ms + finish_ms) / 1e3, finish_ms);
  if (j.contains("ate")) {
    for (const auto& [engine, a] : j["ate"].items())
      if (!a.is_null())
        std::printf("ATE %-8s rmse %.4f m (max %.4f m, %zu poses)\n", engine.c_str(),
                    a["rmse_m"].get<double>(), a["max_m"].get<double>(),
                    a["matched"].get<std::size_t>());
  }
}

#endif  // MAPFUSE_BENCH_FRONTEND_AVAILABLE

}  // namespace

void add_bench_frontend(CLI::App& bench, Context& ctx) {
  auto* cmd = bench.add_subcommand(
      "frontend", "SLAM front-end stages per frame vs Open3D RGB-D odometry, with ATE of both");
  auto o = std::make_shared<FrontendOptions>();
  cmd->add_option("--pipeline", o->pipeline,
                  "Pipeline YAML: frames from robots[0].grabber, stages from slam.{keypoints, "
                  "refiner, graph, optimizer} when present");
  cmd->add_option("--sequence", o->sequence, "7-Scenes sequence folder (without --pipeline)");
  cmd->add_option("--first", o->first, "First frame number (with --sequence)");
  cmd->add_option("--frames", o->frames, "Number of frames");
  cmd->add_option("--keypoints", o->keypoints, "keypoint_registration: a type or {type, params}");
  cmd->add_option("--refiner", o->refiner, "refiner: a type or {type, params}");
  cmd->add_option("--optimizer", o->optimizer, "optimizer: a type or {type, params}");
  cmd->add_option("--builder", o->builder, "graph_builder: a type or {type, params}");
  cmd->add_flag("!--no-open3d", o->open3d, "Skip Open3D's odometry");
  cmd->add_option("--open3d-threads", o->open3d_threads,
                  "OpenMP threads for Open3D (0: Open3D's choice, every core)");
  cmd->add_option("--open3d-depth-max", o->open3d_depth_max_m,
                  "Open3D's depth cut-off in m (default: the refiner's max_depth_m, else 4)");
  cmd->add_flag("!--dynamic-malloc", o->fixed_malloc,
                "Keep glibc's dynamic mmap/trim thresholds (default: fixed for both engines)");
  cmd->add_option("--out", o->out,
                  "Folder for trajectory_mapfuse.txt, trajectory_open3d.txt (TUM) and "
                  "bench_frontend.json");
  cmd->add_option("--progress-every", o->progress_every, "A line on stderr every N frames");
  cmd->add_flag("--json", o->json, "Print one JSON object on stdout instead of the table");
  cmd->callback([o, &ctx] {
#if defined(MAPFUSE_BENCH_FRONTEND_AVAILABLE)
    // The program's registry when it has the stages, else the built-ins of the modules used.
    if (ctx.registry.of<GraphBuilder>().has("keyframe_graph") &&
        ctx.registry.of<Grabber>().has("seven_scenes")) {
      runFrontendBench(*o, ctx.registry);
    } else {
      PluginRegistry registry;
      io::registerBuiltins(registry);
      registration::registerBuiltins(registry);
      graph::registerBuiltins(registry);
      runFrontendBench(*o, registry);
    }
#else
    (void)ctx;
    throw UnavailableError("mapfuse bench frontend needs the graph and io modules in this build");
#endif
  });
}

}  // namespace mapfuse::cli
