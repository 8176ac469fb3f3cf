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
// The engine is mapfuse/bench/frontend.hpp; this file parses the flags.
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/frontend.hpp"

namespace mapfuse::cli {
namespace {

struct FrontendArgs {
  bench::FrontendBenchOptions options;
  JsonOption json;  ///< --json [FILE]
};

}  // namespace

void add_bench_frontend(CLI::App& bench, Context& ctx) {
  auto* cmd = bench.add_subcommand(
      "frontend", "SLAM front-end stages per frame vs Open3D RGB-D odometry, with ATE of both");
  auto o = std::make_shared<FrontendArgs>();
  cmd->add_option("--pipeline", o->options.pipeline,
                  "Pipeline YAML: frames from robots[0].grabber, stages from slam.{keypoints, "
                  "refiner, graph, optimizer} when present");
  cmd->add_option("--sequence", o->options.sequence,
                  "7-Scenes sequence folder (without --pipeline)");
  cmd->add_option("--first", o->options.first, "First frame number (with --sequence)");
  cmd->add_option("--frames", o->options.frames, "How many frames from --first");
  cmd->add_option("--keypoints", o->options.keypoints,
                  "keypoint_registration: a type or {type, params}");
  cmd->add_option("--refiner", o->options.refiner, "refiner: a type or {type, params}");
  cmd->add_option("--optimizer", o->options.optimizer, "optimizer: a type or {type, params}");
  cmd->add_option("--builder", o->options.builder, "graph_builder: a type or {type, params}");
  cmd->add_flag("!--no-open3d", o->options.open3d, "Skip Open3D's odometry");
  cmd->add_option("--open3d-threads", o->options.open3d_threads,
                  "OpenMP threads for Open3D (0: Open3D's choice, every core)");
  cmd->add_option("--open3d-depth-max", o->options.open3d_depth_max_m,
                  "Open3D's depth cut-off in m (default: the refiner's max_depth_m, else 4)");
  cmd->add_flag("!--dynamic-malloc", o->options.fixed_malloc,
                "Keep glibc's dynamic mmap/trim thresholds (default: fixed for both engines)");
  cmd->add_option("-o,--out", o->options.out,
                  "Folder for trajectory_mapfuse.txt, trajectory_open3d.txt (TUM) and "
                  "bench_frontend.json")
      ->type_name("DIR");
  cmd->add_option("--progress-every", o->options.progress_every, "A line on stderr every N frames");
  o->json.add(*cmd);
  cmd->callback([o, &ctx] {
    const bench::BenchReport r = bench::runFrontendBench(o->options, ctx.registry);
    o->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
