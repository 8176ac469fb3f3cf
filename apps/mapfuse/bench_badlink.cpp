// `mapfuse bench badlink PIPELINE [--latency-ms 150] [--link-kbps 2000] [--outage-s 30]
//                      [--outage-at-s 10] [--cap-kbps 1000] [--speed 0] [--out DIR] [--json FILE]`
// Live mapping over a bad radio link (docs/distributed.md "Live over a bad link"): the
// pipeline runs three times, each fusing live,
//   clean   — `mapfuse run` (embedded, live), the reference;
//   badlink — `mapfuse serve` + one `mapfuse agent` per robot on loopback with mutual TLS, every
//             link (agent→server, agent→peer) through a fault proxy (`mapfuse_test_proxy`, beside
//             this program) adding latency, a bandwidth cap and one outage each (staggered 5 s);
//   capped  — the same with the agents' upload budget (--max-upload-kbps) at --cap-kbps;
// and prints per run: wall time, final joint ATE and its difference to the clean run, keyframes in
// the fused map (completeness against the clean run), map points, the agents' catch-up after each
// outage (link back → backlog empty), bytes on the log, keyframes sent at a lower quality.
// The engine is mapfuse/bench/badlink.hpp; this file parses the flags.
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/badlink.hpp"

namespace mapfuse::cli {
namespace {

struct BadLinkArgs {
  bench::BadLinkOptions options;
  JsonOption json;  ///< --json [FILE] (docs/cli.md)
};

}  // namespace

void add_bench_badlink(CLI::App& bench, Context& ctx) {
  auto a = std::make_shared<BadLinkArgs>();
  auto* cmd = bench.add_subcommand(
      "badlink", "Live mapping with every link through a fault proxy (latency, cap, outages)");
  cmd->add_option("pipeline", a->options.pipeline, "Multi-robot pipeline YAML")->required();
  cmd->add_option("--set", a->options.overrides, "Override a pipeline value: key.path=value");
  cmd->add_option("--latency-ms", a->options.latency_ms,
                  "Added to each direction of every link (ms)");
  cmd->add_option("--link-kbps", a->options.link_kbps, "Cap of every link (kbit/s)");
  cmd->add_option("--outage-s", a->options.outage_s, "One outage per link, this long (s)");
  cmd->add_option("--outage-at-s", a->options.outage_at_s,
                  "The first link's outage starts this long after the start; the others 5 s "
                  "apart (s)");
  cmd->add_option("--cap-kbps", a->options.cap_kbps,
                  "The third run's upload budget per robot (--max-upload-kbps; 0: no third run)");
  cmd->add_option("--speed", a->options.speed,
                  "Playback speed (0: as fast as possible, the runs comparable frame for frame; "
                  "1: the recording's pace, frames dropped when a robot falls behind)");
  cmd->add_option("--out,-o", a->options.out, "Folder of the runs");
  a->json.add(*cmd, "the figures");
  cmd->callback([a, &ctx] {
    const bench::BenchReport r = bench::runBadLinkBench(a->options, ctx.registry);
    a->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
