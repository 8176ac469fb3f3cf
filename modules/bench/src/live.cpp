#include "mapfuse/bench/live.hpp"

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>

#include "mapfuse/bench/process.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/format.hpp"
#include "mapfuse/pipeline/multi_robot.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

namespace mapfuse::bench {
namespace fs = std::filesystem;
namespace {

/// The server's figures: the live section of its final report (written after the final version,
/// so it counts that version's publication too) and the final joint ATE.
void readServer(const std::string& out, LiveRun& r) {
  const nlohmann::json report = readJsonFile(fs::path(out) / "report.json");
  r.live = report.at("live");
  r.ate_m = jointAte(report, 0.0);
}

LiveRun runEmbedded(const LiveBenchOptions& a, PluginRegistry& registry,
                    const std::vector<std::string>& sets) {
  const Config cfg = Config::load(a.pipeline, sets);
  RunOptions o;
  o.out_dir = a.out;
  o.progress = false;
  const RunSummary s = runPipeline(cfg, registry, o);
  LiveRun r;
  readServer(a.out, r);
  r.robots = s.report["robots"];
  r.robots_s = s.report.value("robots_wall_time_s", 0.0);
  return r;
}

// --- Over gRPC: `mapfuse serve` and `mapfuse agent`s as processes ---------------------------

/// Where a gRPC run keeps its certificates, store, agents' state and logs: <out>/net.
struct NetRun {
  std::string bin;  ///< this program
  fs::path work;
  std::vector<std::string> sets;  ///< --set k=v ... for every process
  std::string server;             ///< HOST:PORT
  std::map<int, int> robot_ports;
  std::string sim_dir;  ///< a simulated pipeline's rendering
  fs::path log(const std::string& name) const { return work / (name + ".log"); }
  fs::path state(int robot) const { return work / ("state" + std::to_string(robot)); }
  std::vector<std::string> tls(const std::string& who) const {
    return tlsArgs(work / "certs", who);
  }
};

std::unique_ptr<Child> startServer(const NetRun& n, const LiveBenchOptions& a, std::size_t robots) {
  std::vector<std::string> args = {n.bin,
                                   "serve",
                                   "--listen",
                                   n.server,
                                   "--store",
                                   (n.work / "store").string(),
                                   "--robots",
                                   std::to_string(robots),
                                   "--pipeline",
                                   a.pipeline,
                                   "--out",
                                   a.out,
                                   "--exit-after-fuse"};
  args.insert(args.end(), n.sets.begin(), n.sets.end());
  for (const auto& s : n.tls("server")) args.push_back(s);
  return std::make_unique<Child>(args, n.log("server"));
}

std::unique_ptr<Child> startAgent(const NetRun& n, const LiveBenchOptions& a, int robot) {
  std::string peers;
  for (const auto& [id, port] : n.robot_ports)
    if (id != robot)
      peers +=
          (peers.empty() ? "" : ",") + std::to_string(id) + "=127.0.0.1:" + std::to_string(port);
  std::vector<std::string> args = {n.bin,
                                   "agent",
                                   a.pipeline,
                                   "--robot",
                                   std::to_string(robot),
                                   "--server",
                                   n.server,
                                   "--listen",
                                   loopback(n.robot_ports.at(robot)),
                                   "--peers",
                                   peers,
                                   "--state",
                                   n.state(robot).string()};
  if (!n.sim_dir.empty()) args.insert(args.end(), {"--sim-dir", n.sim_dir});
  args.insert(args.end(), n.sets.begin(), n.sets.end());
  for (const auto& s : n.tls("robot-" + std::to_string(robot))) args.push_back(s);
  return std::make_unique<Child>(args, n.log("agent" + std::to_string(robot)));
}

LiveRun runOverGrpc(const LiveBenchOptions& a, PluginRegistry& registry,
                    const std::vector<std::string>& sets) {
  const Config cfg = Config::load(a.pipeline, sets);
  const PipelineSpec spec = parsePipeline(cfg, registry);
  NetRun n;
  n.bin = selfExe();
  n.work = fs::path(a.out) / "net";
  std::error_code ec;  // nothing of an earlier run is read
  fs::remove_all(n.work, ec);
  fs::remove_all(fs::path(a.out) / "live", ec);
  fs::remove(fs::path(a.out) / "report.json", ec);
  fs::create_directories(n.work);
  if (spec.simulate.enabled()) {  // rendered (or reused) as `mapfuse run` does, for --sim-dir
    n.sim_dir = simulationDir(spec, a.out);
    renderSimulation(spec, n.sim_dir);
  }
  std::string ids;
  for (const auto& r : spec.robots) {
    ids += (ids.empty() ? "" : ",") + std::to_string(r.id);
    n.robot_ports[r.id] = freePort();
  }
  n.server = loopback(freePort());
  for (const auto& s : sets) n.sets.insert(n.sets.end(), {"--set", s});
  runToEnd({n.bin, "certs", "--out", (n.work / "certs").string(), "--robots", ids}, n.log("certs"),
           60.0);
  std::vector<std::unique_ptr<Child>> children;
  children.push_back(startServer(n, a, spec.robots.size()));
  for (const auto& r : spec.robots) children.push_back(startAgent(n, a, r.id));
  waitAll(children, a.timeout_s, n.work.string());
  LiveRun run;
  readServer(a.out, run);
  run.robots = nlohmann::json::array();
  for (const auto& r : spec.robots)
    run.robots.push_back(readJsonFile(n.state(r.id) / "agent_report.json"));
  // The agents' processes, from their start to their exit (after the final fusion's answer).
  for (std::size_t i = 1; i < children.size(); ++i)
    run.robots_s = std::max(run.robots_s, children[i]->wallSeconds());
  return run;
}

// --- The figures -----------------------------------------------------------------------------

nlohmann::json latencyJson(const nlohmann::json& t) {
  return {{"count", t.value("count", 0)},
          {"p50_ms", t.value("median_ms", 0.0)},
          {"p95_ms", t.value("p95_ms", 0.0)},
          {"max_ms", t.value("max_ms", 0.0)}};
}

double num(const nlohmann::json& j, const char* key) {
  return j.value(key, 0.0);
}

void latencyLines(std::string& t, const nlohmann::json& j) {
  const auto s = [](const nlohmann::json& t, const char* k) { return t.value(k, 0.0) / 1e3; };
  const nlohmann::json& in = j["latency_in_group_ms"];
  const nlohmann::json& before = j["latency_before_first_link_ms"];
  t += strf(
      "  keyframe made -> its points in the fused map, robot in the group already (%d keyframes): "
      "p50 %.2f s, p95 %.2f s, max %.2f s\n",
      in.value("count", 0), s(in, "p50_ms"), s(in, "p95_ms"), s(in, "max_ms"));
  t += strf(
      "  made before their robot's first link (%d keyframes): in the map %.2f s (p50) to %.2f s "
      "(max) after they were made, waiting for the robots to meet\n",
      before.value("count", 0), s(before, "p50_ms"), s(before, "max_ms"));
  t += strf(
      "  all keyframes: p50 %.2f s, p95 %.2f s; in a published live folder: p50 %.2f s, "
      "p95 %.2f s\n",
      num(j, "latency_p50_ms") / 1e3, num(j, "latency_p95_ms") / 1e3,
      num(j, "publish_latency_p50_ms") / 1e3, num(j, "publish_latency_p95_ms") / 1e3);
  const auto& parts = j["latency_parts_ms"];
  const auto q = [&](const char* part, const char* stat) {
    return parts.value(part, nlohmann::json::object()).value(stat, 0.0) / 1e3;
  };
  t += strf(
      "  latency parts p50/p95: arrival %.2f/%.2f s, queue %.2f/%.2f s, mapping round %.2f/%.2f s; "
      "in the group, the server thread's CPU from arrival to mapping %.2f/%.2f s\n",
      q("arrival", "median_ms"), q("arrival", "p95_ms"), q("queue", "median_ms"),
      q("queue", "p95_ms"), q("round", "median_ms"), q("round", "p95_ms"),
      q("in_group_server_cpu", "median_ms"), q("in_group_server_cpu", "p95_ms"));
}

void stageLines(std::string& t, const nlohmann::json& j) {
  for (const char* key : {"round_ms", "publish_ms"}) {
    t += strf("  %s (wall, p50/p95 ms):", key);
    for (const auto& [stage, stat] : j[key].items())
      t += strf(" %s %.0f/%.0f (x%d)", stage.c_str(), stat.value("median_ms", 0.0),
                stat.value("p95_ms", 0.0), stat.value("count", 0));
    t += strf("\n");
  }
  t += strf("  server CPU by stage (s):");
  for (const auto& [stage, cpu] : j["server_thread_cpu_s_by_stage"].items())
    t += strf(" %s %.2f", stage.c_str(), cpu.get<double>());
  t += strf("\n");
}

}  // namespace

nlohmann::json liveFigures(const LiveBenchOptions& a, const LiveRun& r) {
  const nlohmann::json& live = r.live;
  const std::size_t robots = r.robots.size();
  const double cpu_s = live.value("server_thread_cpu_s", 0.0) + live.value("publisher_cpu_s", 0.0);
  const double share = r.robots_s > 0 && robots > 0 ? 100.0 * cpu_s / r.robots_s / robots : 0.0;
  std::size_t dropped = 0;
  nlohmann::json per_robot = nlohmann::json::array();
  for (const auto& rb : r.robots) {
    dropped += rb.value("frames_dropped_live", 0);
    const nlohmann::json links = rb.value("links", nlohmann::json::object());
    per_robot.push_back({{"name", rb.value("name", "")},
                         {"frames_read", rb.value("frames_read", 0)},
                         {"frames_dropped", rb.value("frames_dropped_live", 0)},
                         {"links_found", links.value("links_found", 0)},
                         {"link_answer_wait_ms", links.value("/timing_ms/answer_wait"_json_pointer,
                                                             nlohmann::json::object())}});
  }
  const auto& lat = live["keyframe_latency_ms"];
  const auto& pub = live["publish_latency_ms"];
  const auto& parts = live["latency_parts_ms"];
  return {{"pipeline", a.pipeline},
          {"transport", a.transport},
          {"speed", a.speed},
          {"robots", robots},
          {"keyframes", live["keyframes"]},
          {"latency_p50_ms", lat["median_ms"]},
          {"latency_p95_ms", lat["p95_ms"]},
          {"latency_max_ms", lat["max_ms"]},
          {"latency_in_group_ms", latencyJson(parts.value("in_group", nlohmann::json::object()))},
          {"latency_before_first_link_ms",
           latencyJson(parts.value("before_first_link", nlohmann::json::object()))},
          {"publish_latency_p50_ms", pub["median_ms"]},
          {"publish_latency_p95_ms", pub["p95_ms"]},
          {"graph_bytes_per_keyframe", live["graph_bytes_per_keyframe"]},
          {"warm_fusions", live["warm_fusions"]},
          {"regroupings", live["regroupings"]},
          {"map_integrations", live["map_integrations"]},
          {"map_reintegrations", live["map_reintegrations"]},
          {"server_cpu_ms_per_keyframe", live["server_cpu_ms_per_keyframe"]},
          {"server_cpu_percent_of_a_core_per_robot", share},
          {"bytes_per_keyframe", live["bytes_per_keyframe"]},
          {"frames_dropped", dropped},
          {"fusions", live["fusions"]},
          {"map_rebuilds", live["map_rebuilds"]},
          {"robots_wall_time_s", r.robots_s},
          {"per_robot", per_robot},
          {"latency_parts_ms", parts},
          {"round_ms", live["round_ms"]},
          {"publish_ms", live.value("publish_ms", nlohmann::json::object())},
          {"server_thread_cpu_s_by_stage", live["server_thread_cpu_s_by_stage"]},
          {"ate_joint_rmse_m", r.ate_m}};
}

std::string liveTable(const nlohmann::json& j) {
  std::string t;
  t += strf("live %s at %.2fx over %s: %zu robots, %d keyframes in %.1f s\n",
            j["pipeline"].get<std::string>().c_str(), num(j, "speed"),
            j["transport"].get<std::string>().c_str(), j["robots"].get<std::size_t>(),
            j["keyframes"].get<int>(), num(j, "robots_wall_time_s"));
  latencyLines(t, j);
  t += strf(
      "  server CPU (its thread and the publisher's): %.1f ms per keyframe, %.1f %% of one "
      "core per robot\n",
      num(j, "server_cpu_ms_per_keyframe"), num(j, "server_cpu_percent_of_a_core_per_robot"));
  t += strf(
      "  stream: %.1f kB per keyframe (graph deltas %.1f kB of it); frames dropped by the "
      "robots: %d\n",
      num(j, "bytes_per_keyframe") / 1e3, num(j, "graph_bytes_per_keyframe") / 1e3,
      j["frames_dropped"].get<int>());
  t += strf(
      "  %d live fusions (%d warm-started, %d regrouped), %d keyframe integrations (%d of them "
      "re-integrations), %d map rebuilds; final joint ATE %.4f m\n",
      j["fusions"].get<int>(), j["warm_fusions"].get<int>(), j["regroupings"].get<int>(),
      j["map_integrations"].get<int>(), j["map_reintegrations"].get<int>(),
      j["map_rebuilds"].get<int>(), num(j, "ate_joint_rmse_m"));
  stageLines(t, j);
  for (const auto& r : j["per_robot"])
    t += strf("  %s: %d frames read, %d dropped, %d links\n", r["name"].get<std::string>().c_str(),
              r["frames_read"].get<int>(), r["frames_dropped"].get<int>(),
              r["links_found"].get<int>());
  t += strf("  load average before: %s, after: %s\n",
            j["load_average_before"].get<std::string>().c_str(),
            j["load_average_after"].get<std::string>().c_str());
  return t;
}

BenchReport runLiveBench(const LiveBenchOptions& a, PluginRegistry& registry) {
  if (a.transport != "embedded" && a.transport != "grpc")
    throw ConfigError("--transport: embedded or grpc (got '" + a.transport + "')");
  std::vector<std::string> sets = {"fusion.mode=live", "playback.speed=" + std::to_string(a.speed),
                                   "outputs.snapshots=[]"};
  if (a.period_s >= 0) sets.push_back("fusion.live.period_s=" + std::to_string(a.period_s));
  sets.insert(sets.end(), a.overrides.begin(), a.overrides.end());
  const std::string load_before = loadAverage();
  const LiveRun r =
      a.transport == "grpc" ? runOverGrpc(a, registry, sets) : runEmbedded(a, registry, sets);
  BenchReport report;
  report.json = liveFigures(a, r);
  report.json["load_average_before"] = load_before;
  report.json["load_average_after"] = loadAverage();
  report.table = liveTable(report.json);
  return report;
}

}  // namespace mapfuse::bench
