// `mapfuse bench gicp`: fast_gicp side by side with PCL's (and, when built, Open3D's) GICP on the
// same pair of depth images, many repetitions, ratios from one run (issue 4, DESIGN §7).
//
// What is timed: fast_gicp from the depth images (voxel grid, covariances, registration and
// information matrix); PCL and Open3D from the same voxel clouds (their covariances, kd-trees and
// registration), i.e. their cloud creation is free.
// The engine is mapfuse/bench/gicp.hpp; this file parses the flags.
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/gicp.hpp"

namespace mapfuse::cli {
namespace {

struct GicpArgs {
  bench::GicpBenchOptions options;
  JsonOption json;         ///< --json [FILE]
  FrameRangeOption range;  ///< --sequence: --first/--frames of the folder (every frame by default)
};

}  // namespace

void add_bench_gicp(CLI::App& bench, Context& /*ctx*/) {
  auto* cmd = bench.add_subcommand("gicp", "fast_gicp vs PCL / Open3D GICP on two depth images");
  auto o = std::make_shared<GicpArgs>();
  auto* source = cmd->add_option("--source", o->options.source, "Source depth image (16-bit PNG)");
  auto* target = cmd->add_option("--target", o->options.target, "Target depth image (16-bit PNG)");
  auto* sequence = cmd->add_option(
      "--sequence", o->options.sequence,
      "Folder of frame-XXXXXX.depth.png + .pose.txt: failure rate over every frame pair");
  sequence->excludes(source)->excludes(target);
  cmd->add_option("--gaps", o->options.gaps, "--sequence: frame gaps i -> i+gap (default 1,5)")
      ->delimiter(',');
  cmd->add_option("--stride", o->options.stride, "--sequence: every K-th frame as target");
  o->range.add(*cmd, /*old_last=*/true);
  cmd->add_option("--max-translation-error", o->options.max_translation_error_m,
                  "--sequence: failure above this translation error, m");
  cmd->add_option("--max-rotation-error-deg", o->options.max_rotation_error_deg,
                  "--sequence: failure above this rotation error, degrees");
  cmd->add_option("--intrinsics", o->options.intrinsics,
                  "fx,fy,cx,cy in pixels (default: 7-Scenes)")
      ->delimiter(',')
      ->expected(4);
  cmd->add_option("--depth-scale", o->options.depth_scale, "Depth units per metre (7-Scenes 1000)");
  cmd->add_option("--voxel", o->options.voxel_m, "Voxel size in metres");
  cmd->add_option("--threads", o->options.threads, "Threads per engine");
  cmd->add_option("--repetitions", o->options.repetitions, "Timed runs per engine");
  cmd->add_option("--engines", o->options.engines, "fast_gicp, pcl_gicp, pcl_icp, open3d_gicp")
      ->delimiter(',');
  o->json.add(*cmd);
  cmd->callback([o] {
    if (!o->options.sequence.empty()) {
      o->options.first = o->range.first;
      o->options.last = o->range.last();
    }
    const bench::BenchReport r = bench::runGicpBench(o->options);
    o->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
