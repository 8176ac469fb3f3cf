// `mapfuse bench pgo FILE...`: per dataset, time and final SE-Sync objective of the ceres optimizer
// with each initialisation side by side, and of PCL's LUM and ELCH where they can run, in one run.
// Known benchmarks print the ratio to the certified optimum of Rosen et al. (IJRR 2019, Table 1).
// The engine is mapfuse/bench/pgo.hpp; this file parses the flags.
#include <memory>

#include "cli.hpp"
#include "mapfuse/bench/pgo.hpp"

namespace mapfuse::cli {
namespace {

struct PgoBenchArgs {
  bench::PgoBenchOptions options;
  JsonOption json;  ///< --json [FILE]
};

}  // namespace

void add_bench_pgo(CLI::App& bench, Context& /*ctx*/) {
  auto* cmd =
      bench.add_subcommand("pgo", "Pose-graph optimization: time and final SE-Sync objective");
  auto a = std::make_shared<PgoBenchArgs>();
  cmd->add_option("files", a->options.files, "g2o files")->required()->check(CLI::ExistingFile);
  cmd->add_option("--init", a->options.inits, "Initialisations of the ceres optimizer to compare")
      ->capture_default_str();
  cmd->add_flag("!--no-pcl", a->options.with_pcl, "Skip PCL's LUM and ELCH");
  cmd->add_option("--threads", a->options.threads, "Solver threads")->capture_default_str();
  cmd->add_option("--repeat", a->options.repeat, "Runs per configuration; the fastest is shown")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  a->json.add(*cmd, "the rows (a JSON array)");
  cmd->callback([a] {
    const bench::BenchReport r = bench::runPgoBench(a->options);
    a->json.emit(r.json.dump(2) + "\n", r.table);
  });
}

}  // namespace mapfuse::cli
