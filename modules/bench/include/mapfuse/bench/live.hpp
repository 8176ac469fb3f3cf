#pragma once
// `mapfuse bench live`: a multi-robot pipeline run in live mode, its recordings played at their
// timestamps (playback.speed), and what the live server did: per keyframe the latency from its
// creation on the robot to its points in the server's fused map (p50/p95, for the keyframes whose
// robot was in the group already and apart for those made before their robot's first link; and
// to a published live folder), the server's CPU time per keyframe and as a share of one core per
// robot, the bytes per keyframe on the stream (keyframes and graph deltas), the frames the robots
// dropped, the load average around the run.
//
// Transport "embedded" runs robots and server in this process; "grpc" runs `mapfuse serve` and
// one `mapfuse agent` per robot as separate processes over loopback with mutual TLS (certificates
// made by `mapfuse certs`). Both read the figures from the server's <out>/report.json (its `live`
// section).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/bench/report.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse::bench {

struct LiveBenchOptions {
  std::string pipeline;
  std::vector<std::string> overrides;
  double speed = 1.0;
  double period_s = -1.0;  ///< < 0: the pipeline's fusion.live.period_s
  std::string transport = "embedded";
  double timeout_s = 1800.0;  ///< grpc: the processes are stopped after this long
  std::string out = "out/bench_live";
};

/// What a run gives the figures, whichever transport ran it.
struct LiveRun {
  nlohmann::json live;    ///< the server's report.json `live` section
  nlohmann::json robots;  ///< per robot, its runner's report (frames read, dropped, links)
  double robots_s = 0.0;  ///< the robots' wall time
  double ate_m = 0.0;     ///< final joint ATE (group 1)
};

/// Runs the benchmark (ConfigError for a transport it does not know).
BenchReport runLiveBench(const LiveBenchOptions& options, PluginRegistry& registry);

/// The figures of one run (the JSON of the benchmark, without the load averages).
nlohmann::json liveFigures(const LiveBenchOptions& options, const LiveRun& run);

/// The table of the figures (the load averages included).
std::string liveTable(const nlohmann::json& figures);

}  // namespace mapfuse::bench
