#pragma once
// `mapfuse bench pgo`: per g2o file, time and final SE-Sync objective of the ceres optimizer
// with each initialisation side by side, and of PCL's LUM and ELCH where they can run, in one run.
// Known benchmarks give the ratio to the certified optimum of Rosen et al. (IJRR 2019, Table 1).
#include <string>
#include <vector>

#include "mapfuse/bench/report.hpp"

namespace mapfuse::bench {

struct PgoBenchOptions {
  std::vector<std::string> files;
  std::vector<std::string> inits{"odometry", "chordal", "spanning_tree"};
  bool with_pcl = true;
  int threads = 1;
  int repeat = 1;
};

BenchReport runPgoBench(const PgoBenchOptions& a);

}  // namespace mapfuse::bench
