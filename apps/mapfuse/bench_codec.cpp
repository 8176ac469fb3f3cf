// `mapfuse bench codec --sequence DIR`: bytes and encode/decode time per frame of the keyframe
// codec's depth and colour codecs (DESIGN §6: "the codec is chosen for size and speed"), side by
// side with what a user would otherwise pick (OpenCV's imencode PNG / JPEG, zstd of the raw
// depth) as ratios, and whole keyframes of every codec profile. DIR is a 7-Scenes folder or a
// TUM-layout folder (the simulator writes those). Times are CPU time of the process (the machine
// is shared; wall time is printed too); the check that depth came back exact is not timed, nor
// the colour's PSNR against the input. `--kinds frame` (or depth, colour) measures only those
// rows, e.g. to profile one of them.
// The engine is mapfuse/bench/codec.hpp; this file parses the flags.
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/codec.hpp"

namespace mapfuse::cli {
namespace {

struct CodecBenchArgs {
  bench::CodecBenchOptions options;
  JsonOption json;  ///< --json [FILE]
};

}  // namespace

void add_bench_codec(CLI::App& bench, Context& /*ctx*/) {
  auto o = std::make_shared<CodecBenchArgs>();
  auto* cmd =
      bench.add_subcommand("codec", "Keyframe codecs: bytes and encode/decode ms per frame");
  cmd->add_option("--sequence", o->options.sequence,
                  "7-Scenes folder (frame-XXXXXX.*) or TUM-layout folder (rgb.txt, depth.txt)")
      ->required();
  cmd->add_option("--frames", o->options.frames, "Frames to measure");
  cmd->add_option("--stride", o->options.stride, "Every K-th frame of the folder");
  cmd->add_option("--units-per-metre", o->options.units_per_metre,
                  "Depth quantisation of the codec");
  cmd->add_option("--jpeg-quality", o->options.jpeg_qualities, "JPEG qualities to compare");
  o->json.add(*cmd);
  cmd->add_option("--kinds", o->options.kinds,
                  "Rows to measure: depth, colour, frame (default all)");
  cmd->callback([o] {
    const bench::BenchReport r = bench::runCodecBench(o->options);
    o->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
