#include "mapfuse/bench/pgo.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "mapfuse/core/format.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/graph/optimizer.hpp"
#include "mapfuse/io/g2o.hpp"

namespace mapfuse::bench {
namespace {

/// Certified optima (Rosen et al., "SE-Sync", IJRR 2019, Table 1), for the ratio column only.
double certifiedOptimum(const std::string& stem) {
  static const std::map<std::string, double> known = {{"sphere2500", 1.687e3},
                                                      {"parking-garage", 1.263},
                                                      {"torus3D", 2.423e4},
                                                      {"cubicle", 7.171e2}};
  const auto it = known.find(stem);
  return it == known.end() ? 0.0 : it->second;
}

struct Row {
  std::string dataset, optimizer, init;
  graph::OptimizeResult result;
  double read_ms = 0, write_ms = 0, end_to_end_ms = 0;  ///< best of `repeat`
};

nlohmann::json toJson(const std::vector<Row>& rows) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& r : rows) {
    const double f_star = certifiedOptimum(r.dataset);
    out.push_back({{"dataset", r.dataset},
                   {"optimizer", r.optimizer},
                   {"init", r.init},
                   {"usable", r.result.usable},
                   {"reason", r.result.reason},
                   {"iterations", r.result.iterations},
                   {"final_se_sync", r.result.final_cost.se_sync},
                   {"final_chi2", r.result.final_cost.chi2},
                   {"ratio_to_certified", f_star > 0 ? r.result.final_cost.se_sync / f_star : 0.0},
                   {"time_ms",
                    {{"read", r.read_ms},
                     {"init", r.result.init_ms},
                     {"optimize", r.result.solve_ms},
                     {"write", r.write_ms},
                     {"end_to_end", r.end_to_end_ms}}}});
  }
  return out;
}

std::string table(const std::vector<Row>& rows) {
  std::string t;
  char line[512];
  std::snprintf(line, sizeof(line), "%-16s %-9s %-14s %5s %13s %9s %9s %9s %9s %9s  %s\n",
                "dataset", "optimizer", "init", "iter", "final F", "F/F*", "read ms", "init ms",
                "opt ms", "total ms", "result");
  t += line;
  for (const auto& r : rows) {
    const double f_star = certifiedOptimum(r.dataset);
    char ratio[32] = "-";
    if (f_star > 0)
      std::snprintf(ratio, sizeof(ratio), "%.4f", r.result.final_cost.se_sync / f_star);
    std::snprintf(line, sizeof(line), "%-16s %-9s %-14s %5d %13.6g %9s %9.1f %9.1f %9.1f %9.1f  ",
                  r.dataset.c_str(), r.optimizer.c_str(), r.init.c_str(), r.result.iterations,
                  r.result.final_cost.se_sync, ratio, r.read_ms, r.result.init_ms,
                  r.result.solve_ms, r.end_to_end_ms);
    t += line + (r.result.usable ? std::string("usable") : r.result.reason) + "\n";
  }
  return t;
}

}  // namespace

BenchReport runPgoBench(const PgoBenchOptions& a) {
  PluginRegistry registry;
  graph::registerBuiltins(registry);
  auto& optimizers = registry.of<graph::Optimizer>();
  std::vector<Row> rows;
  for (const auto& file : a.files) {
    const std::string stem = std::filesystem::path(file).stem().string();
    std::vector<std::pair<std::string, std::string>> runs;  // optimizer, yaml params
    for (const auto& init : a.inits)
      runs.emplace_back("ceres",
                        "{init: " + init + ", threads: " + std::to_string(a.threads) + "}");
    if (a.with_pcl) {
      runs.emplace_back("pcl_lum", "{}");
      runs.emplace_back("pcl_elch", "{}");
    }
    const std::string tmp = (std::filesystem::temp_directory_path() /
                             ("mapfuse-bench-pgo-" + std::to_string(::getpid()) + ".g2o"))
                                .string();
    for (const auto& [type, yaml] : runs) {
      const Config cfg = Config::fromString(yaml, "<bench>");
      auto optimizer = optimizers.create(cfg, StageSpec{type, cfg.root(), cfg.root()});
      Row best;
      for (int k = 0; k < a.repeat; ++k) {
        Row row;
        row.dataset = stem;
        row.optimizer = type;
        // End to end, as `mapfuse optimize` does it: read, initialise + optimize, write.
        auto t0 = std::chrono::steady_clock::now();
        PoseGraph g = io::readG2o(file);
        row.read_ms = msSince(t0);
        row.result = optimizer->optimize(g);
        const auto tw = std::chrono::steady_clock::now();
        if (row.result.usable) io::writeG2o(g, tmp);
        row.write_ms = msSince(tw);
        row.end_to_end_ms = msSince(t0);
        row.init = graph::toString(row.result.init);
        if (k == 0 || row.end_to_end_ms < best.end_to_end_ms) best = row;
      }
      rows.push_back(best);
    }
    std::filesystem::remove(tmp);
  }

  return {toJson(rows), table(rows)};
}

}  // namespace mapfuse::bench
