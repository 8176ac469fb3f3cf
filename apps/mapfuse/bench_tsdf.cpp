// `mapfuse bench tsdf`: the TSDF mapper beside Open3D's ScalableTSDFVolume (when built) on the
// same 7-Scenes frames at their ground-truth poses, one thread each, ratios from one run
// (issue 10, DESIGN §7). Engines run one after the other, each over a fresh read of the frames,
// so the peak RSS printed after the mapfuse engine is its own (plus the program's baseline).
//
// What is timed: integration of one frame (mapfuse: Mapper::integrate on the decoded frame;
// Open3D: ScalableTSDFVolume::Integrate on an RGBDImage already built from the same buffers) and
// the final mesh extraction. Decoding the images is never timed.
// The engine is mapfuse/bench/tsdf.hpp; this file parses the flags.
#include <cstdlib>
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/tsdf.hpp"

namespace mapfuse::cli {
namespace {

struct TsdfBenchArgs {
  bench::TsdfBenchOptions options;
  JsonOption json;  ///< --json [FILE]
  FrameRangeOption range;
};

}  // namespace

void add_bench_tsdf(CLI::App& bench, Context& /*ctx*/) {
  auto* cmd = bench.add_subcommand(
      "tsdf", "TSDF integration and meshing: mapfuse vs Open3D ScalableTSDFVolume on 7-Scenes");
  auto o = std::make_shared<TsdfBenchArgs>();
  if (const char* data = std::getenv("MAPFUSE_DATA"); data && *data)
    o->options.sequence = std::string(data) + "/7scenes-redkitchen";
  cmd->add_option("--sequence", o->options.sequence,
                  "7-Scenes folder (frame-XXXXXX.{color.jpg,depth.png,pose.txt}); default "
                  "$MAPFUSE_DATA/7scenes-redkitchen")
      ->required(o->options.sequence.empty());
  o->range.add(*cmd, /*old_last=*/true);
  cmd->add_option("--stride", o->options.stride, "Every n-th frame")->capture_default_str();
  cmd->add_option("--voxel", o->options.tsdf.voxel_size_m, "Voxel size, m")->capture_default_str();
  cmd->add_option("--truncation", o->options.tsdf.truncation_m, "Truncation distance, m")
      ->capture_default_str();
  cmd->add_option("--max-depth", o->options.tsdf.max_depth_m, "Farthest depth used, m")
      ->capture_default_str();
  cmd->add_option("--engines", o->options.engines, "mapfuse, open3d")->delimiter(',');
  cmd->add_option("--mesh", o->options.mesh_path, "Write mapfuse's mesh to this PLY")
      ->type_name("FILE");
  cmd->add_flag("!--no-compare", o->options.compare,
                "Do not score mapfuse's mesh against Open3D's");
  o->json.add(*cmd);
  cmd->callback([o] {
    o->options.first = o->range.first;
    o->options.last = o->range.last(o->options.stride);
    o->options.quiet = o->json.toStdout();
    const bench::BenchReport r = bench::runTsdfBench(o->options);
    o->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
