// `mapfuse bench live PIPELINE [--speed X] [--period S] [--transport embedded|grpc] [--set k=v]...
// [--out DIR]`: a multi-robot pipeline run in live mode, its recordings played at their timestamps
// (playback.speed), and what the live server did: per keyframe the latency from its creation on
// the robot to its points in the server's fused map (p50/p95, for the keyframes whose robot was in
// the group already and apart for those made before their robot's first link; and to a published
// live folder), the server's CPU time per keyframe and as a share of one core per robot, the bytes
// per keyframe on the stream (keyframes and graph deltas), the frames the robots dropped, the load
// average around the run. `--transport embedded` (default) runs robots and server in this process;
// `--transport grpc` runs `mapfuse serve` and one `mapfuse agent` per robot as separate processes
// over loopback with mutual TLS (certificates made by `mapfuse certs`). The engine is
// mapfuse/bench/live.hpp; this file parses the flags.
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/live.hpp"

namespace mapfuse::cli {
namespace {

struct LiveBenchArgs {
  bench::LiveBenchOptions options;
  JsonOption json;  ///< --json [FILE] (docs/cli.md)
};

}  // namespace

void add_bench_live(CLI::App& bench, Context& ctx) {
  auto a = std::make_shared<LiveBenchArgs>();
  auto* cmd = bench.add_subcommand("live", "Live multi-robot mapping: latency, server CPU, bytes");
  cmd->add_option("pipeline", a->options.pipeline, "Multi-robot pipeline YAML")->required();
  cmd->add_option("--set", a->options.overrides, "Override a value: key.path=value (repeatable)");
  cmd->add_option("--speed", a->options.speed, "Playback speed of the recordings (1: real time)")
      ->capture_default_str();
  cmd->add_option("--period", a->options.period_s,
                  "Live fusion period (s; default: the pipeline's)");
  cmd->add_option("--transport", a->options.transport,
                  "embedded: robots and server in this process; grpc: mapfuse serve and one "
                  "mapfuse agent per robot, separate processes over loopback with mutual TLS")
      ->capture_default_str();
  cmd->add_option("--timeout", a->options.timeout_s, "grpc: stop the processes after this long (s)")
      ->capture_default_str();
  cmd->add_option("--out,-o", a->options.out, "Output folder")->capture_default_str();
  a->json.add(*cmd);
  cmd->callback([a, &ctx] {
    const bench::BenchReport r = bench::runLiveBench(a->options, ctx.registry);
    a->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
