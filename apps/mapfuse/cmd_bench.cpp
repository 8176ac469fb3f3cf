// `mapfuse bench <name>`: whole-stage benchmarks side by side with the libraries users would pick
// instead (PCL, Open3D), printing ratios from one run (DESIGN §7).
#include "cli.hpp"

namespace mapfuse::cli {

void add_bench_command(CLI::App& app, Context& ctx) {
  auto* bench = app.add_subcommand("bench", "Benchmarks against PCL / Open3D, ratios from one run");
  bench->require_subcommand(1);
#define MAPFUSE_BENCH(name) add_bench_##name(*bench, ctx);
#include "benches.inc"
#undef MAPFUSE_BENCH
  (void)ctx;
}

}  // namespace mapfuse::cli
