// `mapfuse bench live PIPELINE [--speed X] [--period S] [--set k=v]... [--out DIR]`: a multi-robot
// pipeline run embedded in live mode, its recordings played at their timestamps (playback.speed),
// and what the live server did: per keyframe the latency from its creation on the robot to its
// points in the server's fused map (p50/p95; and to a published live folder), the server thread's
// CPU time per keyframe and as a share of one core per robot, the bytes per keyframe on the stream
// (keyframes and graph deltas), the frames the robots dropped, the load average around the run.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

namespace mapfuse::cli {
namespace {

/// The first three fields of /proc/loadavg ("" where there is none): CPU figures need it beside.
std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return in ? a + " " + b + " " + c : "";
}

struct LiveBenchArgs {
  std::string pipeline;
  std::vector<std::string> overrides;
  double speed = 1.0;
  double period_s = -1.0;  ///< < 0: the pipeline's fusion.live.period_s
  std::string out = "out/bench_live";
  JsonOption json;  ///< --json [FILE] (docs/cli.md)
};

void run(const LiveBenchArgs& a, Context& ctx) {
  std::vector<std::string> sets = {"fusion.mode=live", "playback.speed=" + std::to_string(a.speed),
                                   "outputs.snapshots=[]"};
  if (a.period_s >= 0) sets.push_back("fusion.live.period_s=" + std::to_string(a.period_s));
  const std::string load_before = loadAverage();
  sets.insert(sets.end(), a.overrides.begin(), a.overrides.end());
  const Config cfg = Config::load(a.pipeline, sets);
  RunOptions o;
  o.out_dir = a.out;
  o.progress = false;
  const RunSummary s = runPipeline(cfg, ctx.registry, o);
  const nlohmann::json& live = s.report.at("live");
  const double robots_s = s.report.value("robots_wall_time_s", 0.0);
  const std::size_t robots = s.report["robots"].size();
  const double cpu_s = live.value("server_thread_cpu_s", 0.0) + live.value("publisher_cpu_s", 0.0);
  const double share = robots_s > 0 && robots > 0 ? 100.0 * cpu_s / robots_s / robots : 0.0;
  std::size_t dropped = 0;
  nlohmann::json per_robot = nlohmann::json::array();
  for (const auto& r : s.report["robots"]) {
    dropped += r.value("frames_dropped_live", 0);
    const nlohmann::json links = r.value("links", nlohmann::json::object());
    per_robot.push_back({{"name", r.value("name", "")},
                         {"frames_read", r.value("frames_read", 0)},
                         {"frames_dropped", r.value("frames_dropped_live", 0)},
                         {"links_found", links.value("links_found", 0)},
                         {"link_answer_wait_ms", links.value("/timing_ms/answer_wait"_json_pointer,
                                                             nlohmann::json::object())}});
  }
  const auto& lat = live["keyframe_latency_ms"];
  const auto& pub = live["publish_latency_ms"];
  nlohmann::json j = {
      {"pipeline", a.pipeline},
      {"speed", a.speed},
      {"robots", robots},
      {"keyframes", live["keyframes"]},
      {"latency_p50_ms", lat["median_ms"]},
      {"latency_p95_ms", lat["p95_ms"]},
      {"latency_max_ms", lat["max_ms"]},
      {"publish_latency_p50_ms", pub["median_ms"]},
      {"publish_latency_p95_ms", pub["p95_ms"]},
      {"graph_bytes_per_keyframe", live["graph_bytes_per_keyframe"]},
      {"warm_fusions", live["warm_fusions"]},
      {"regroupings", live["regroupings"]},
      {"map_integrations", live["map_integrations"]},
      {"map_reintegrations", live["map_reintegrations"]},
      {"load_average_before", load_before},
      {"load_average_after", loadAverage()},
      {"server_cpu_ms_per_keyframe", live["server_cpu_ms_per_keyframe"]},
      {"server_cpu_percent_of_a_core_per_robot", share},
      {"bytes_per_keyframe", live["bytes_per_keyframe"]},
      {"frames_dropped", dropped},
      {"fusions", live["fusions"]},
      {"map_rebuilds", live["map_rebuilds"]},
      {"robots_wall_time_s", robots_s},
      {"per_robot", per_robot},
      {"latency_parts_ms", live["latency_parts_ms"]},
      {"round_ms", live["round_ms"]},
      {"server_thread_cpu_s_by_stage", live["server_thread_cpu_s_by_stage"]},
      {"ate_joint_rmse_m",
       s.report["accuracy"].value("/group1/ate_joint/translation_m/rmse"_json_pointer, 0.0)}};
  if (!a.json.target().empty()) {
    writeOutput(a.json.target(), j.dump(2) + "\n");
    if (a.json.toStdout()) return;
  }
  std::printf("live %s at %.2fx: %zu robots, %d keyframes in %.1f s\n", a.pipeline.c_str(), a.speed,
              robots, j["keyframes"].get<int>(), robots_s);
  std::printf(
      "  keyframe made -> its points in the fused map: p50 %.0f ms, p95 %.0f ms, max %.0f ms\n",
      j["latency_p50_ms"].get<double>(), j["latency_p95_ms"].get<double>(),
      j["latency_max_ms"].get<double>());
  std::printf(
      "  server CPU (its thread and the background map-file writes): %.1f ms per keyframe, %.1f "
      "%% of one core per robot\n",
      j["server_cpu_ms_per_keyframe"].get<double>(), share);
  std::printf("  ... in a published live folder: p50 %.0f ms, p95 %.0f ms\n",
              j["publish_latency_p50_ms"].get<double>(), j["publish_latency_p95_ms"].get<double>());
  std::printf(
      "  stream: %.1f kB per keyframe (graph deltas %.1f kB of it); frames dropped by the robots: "
      "%zu\n",
      j["bytes_per_keyframe"].get<double>() / 1e3,
      j["graph_bytes_per_keyframe"].get<double>() / 1e3, dropped);
  std::printf(
      "  %d live fusions (%d warm-started, %d regrouped), %d keyframe integrations (%d of them "
      "re-integrations), %d map rebuilds; final joint ATE %.4f m\n",
      j["fusions"].get<int>(), j["warm_fusions"].get<int>(), j["regroupings"].get<int>(),
      j["map_integrations"].get<int>(), j["map_reintegrations"].get<int>(),
      j["map_rebuilds"].get<int>(), j["ate_joint_rmse_m"].get<double>());
  const auto& parts = j["latency_parts_ms"];
  const auto q = [&](const char* part, const char* stat) {
    return parts[part].value(stat, 0.0) / 1e3;
  };
  std::printf(
      "  latency parts p50/p95: arrival %.2f/%.2f s, queue %.2f/%.2f s, mapping round %.2f/%.2f s; "
      "keyframes that waited for their graph %d, for a link %d\n",
      q("arrival", "median_ms"), q("arrival", "p95_ms"), q("queue", "median_ms"),
      q("queue", "p95_ms"), q("round", "median_ms"), q("round", "p95_ms"),
      parts.value("keyframes_that_waited_for_their_graph", 0),
      parts.value("keyframes_that_waited_for_a_link", 0));
  std::printf(
      "  keyframes whose robot was in the group already (%d): made -> in the fused map p50 %.2f "
      "s, p95 %.2f s\n",
      parts["in_group"].value("count", 0), q("in_group", "median_ms"), q("in_group", "p95_ms"));
  std::printf(
      "  ... of it the server thread's CPU between their arrival and their mapping: p50 %.2f s, "
      "p95 %.2f s (a core of its own, plus up to one period's wait)\n",
      q("in_group_server_cpu", "median_ms"), q("in_group_server_cpu", "p95_ms"));
  std::printf("  per round (wall, p50/p95 ms):");
  for (const auto& [stage, t] : j["round_ms"].items())
    std::printf(" %s %.0f/%.0f (x%d)", stage.c_str(), t.value("median_ms", 0.0),
                t.value("p95_ms", 0.0), t.value("count", 0));
  std::printf("\n  server thread CPU by stage (s):");
  for (const auto& [stage, cpu] : j["server_thread_cpu_s_by_stage"].items())
    std::printf(" %s %.2f", stage.c_str(), cpu.get<double>());
  std::printf("\n");
  for (const auto& r : per_robot)
    std::printf("  %s: %d frames read, %d dropped, %d links\n",
                r["name"].get<std::string>().c_str(), r["frames_read"].get<int>(),
                r["frames_dropped"].get<int>(), r["links_found"].get<int>());
  std::printf("  load average before: %s, after: %s\n", load_before.c_str(), loadAverage().c_str());
}

}  // namespace

void add_bench_live(CLI::App& bench, Context& ctx) {
  auto a = std::make_shared<LiveBenchArgs>();
  auto* cmd = bench.add_subcommand("live", "Live multi-robot mapping: latency, server CPU, bytes");
  cmd->add_option("pipeline", a->pipeline, "Multi-robot pipeline YAML")->required();
  cmd->add_option("--set", a->overrides, "Override a value: key.path=value (repeatable)");
  cmd->add_option("--speed", a->speed, "Playback speed of the recordings (1: real time)")
      ->capture_default_str();
  cmd->add_option("--period", a->period_s, "Live fusion period (s; default: the pipeline's)");
  cmd->add_option("--out,-o", a->out, "Output folder")->capture_default_str();
  a->json.add(*cmd);
  cmd->callback([a, &ctx] { run(*a, ctx); });
}

}  // namespace mapfuse::cli
