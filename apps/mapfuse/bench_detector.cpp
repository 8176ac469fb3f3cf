// `mapfuse bench detector --sequence DIR [--frames N] [--variant 'NAME={type: T, params: {...}}']`:
// time per 640x480 frame of detector stages on one core. OpenCV's thread pool is set to one thread
// for the duration of this command only (restored afterwards), so the figures are one-core figures
// whatever the machine. Default variants: haar_histogram at its defaults with and without the
// grey-histogram verification (their difference is the verification's cost), and the apriltag
// baseline when it is built. Thread CPU time and wall time; the machine may be shared, so run it
// twice.
// The engine is mapfuse/bench/detector.hpp; this file parses the flags.
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/detector.hpp"

namespace mapfuse::cli {
namespace {

struct DetectorBenchArgs {
  bench::DetectorBenchOptions options;
  JsonOption json;  ///< --json [FILE]
};

}  // namespace

void add_bench_detector(CLI::App& bench, Context& ctx) {
  auto* cmd = bench.add_subcommand("detector", "Robot detector: ms per frame on one core");
  auto a = std::make_shared<DetectorBenchArgs>();
  cmd->add_option("--sequence", a->options.sequence, "Simulated robot folder (associations.txt)")
      ->required();
  cmd->add_option("--frames", a->options.frames, "Frames timed (evenly spread over the sequence)");
  cmd->add_option("--variant", a->options.variants,
                  "NAME={type: T, params: {...}} detector stage to time (repeatable); default: "
                  "haar_histogram with and without verification, apriltag");
  a->json.add(*cmd, "the rows (a JSON array)");
  cmd->callback([a, &ctx] {
    const bench::BenchReport r = bench::runDetectorBench(a->options, ctx.registry);
    a->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
