#pragma once
// `mapfuse bench detector`: time per 640x480 frame of detector stages on one core. OpenCV's
// thread pool is set to one thread while it runs (restored afterwards), so the figures are
// one-core figures whatever the machine. Default variants: haar_histogram at its defaults with
// and without the grey-histogram verification (their difference is the verification's cost),
// and the apriltag baseline when it is built. Thread CPU time and wall time.
#include <string>
#include <vector>

#include "mapfuse/bench/report.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse::bench {

struct DetectorBenchOptions {
  std::string sequence;
  int frames = 200;
  std::vector<std::string> variants;  ///< NAME=STAGE_YAML
};

BenchReport runDetectorBench(const DetectorBenchOptions& options, PluginRegistry& registry);

}  // namespace mapfuse::bench
