#pragma once
// `mapfuse bench badlink`: live mapping over a bad radio link (docs/distributed.md "Live over a
// bad link"). The pipeline runs three times, each fusing live:
//   clean   — `mapfuse run` (embedded, live), the reference;
//   badlink — `mapfuse serve` + one `mapfuse agent` per robot on loopback with mutual TLS, every
//             link (agent→server, agent→peer) through a fault proxy (`mapfuse_test_proxy`, beside
//             the program) adding latency, a bandwidth cap and one outage each (staggered 5 s);
//   capped  — the same with the agents' upload budget (--max-upload-kbps) at cap_kbps;
// and gives per run: wall time, final joint ATE and its difference to the clean run, keyframes in
// the fused map (completeness against the clean run), map points, the agents' catch-up after each
// outage (link back → backlog empty), bytes on the log, keyframes sent at a lower quality.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/bench/report.hpp"
#include "mapfuse/core/registry.hpp"

namespace mapfuse::bench {

struct BadLinkOptions {
  std::string pipeline;
  std::vector<std::string> overrides;
  double latency_ms = 150;
  double link_kbps = 2000;
  double outage_s = 30;
  double outage_at_s = 10;
  double cap_kbps = 1000;
  double speed = 0.0;  ///< 0: as fast as possible (deterministic), 1: the recording's pace
  std::string out = "out/bench_badlink";
};

BenchReport runBadLinkBench(const BadLinkOptions& options, PluginRegistry& registry);

/// One run's figures from its report.json in `dir` (and the agents' reports; those missing are
/// skipped: an agent that failed wrote none).
nlohmann::json badLinkRunFigures(const std::string& name, const std::filesystem::path& dir,
                                 double wall_s,
                                 const std::vector<std::filesystem::path>& agent_reports);

/// Adds to every run its ATE difference (mm) and keyframe and point ratios to runs[0], the
/// clean run.
void compareToClean(nlohmann::json& runs);

/// The table of the benchmark's JSON.
std::string badLinkTable(const nlohmann::json& figures);

}  // namespace mapfuse::bench
