// `mapfuse bench live PIPELINE [--speed X] [--period S] [--transport embedded|grpc] [--set k=v]...
// [--out DIR]`: a multi-robot pipeline run in live mode, its recordings played at their timestamps
// (playback.speed), and what the live server did: per keyframe the latency from its creation on
// the robot to its points in the server's fused map (p50/p95, for the keyframes whose robot was in
// the group already and apart for those made before their robot's first link; and to a published
// live folder), the server's CPU time per keyframe and as a share of one core per robot, the bytes
// per keyframe on the stream (keyframes and graph deltas), the frames the robots dropped, the load
// average around the run. `--transport embedded` (default) runs robots and server in this process;
// `--transport grpc` runs `mapfuse serve` and one `mapfuse agent` per robot as separate processes
// over loopback with mutual TLS (certificates made by `mapfuse certs`). Both read the figures from
// the server's <out>/live/report.json (its `live` section).
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <netinet/in.h>

#include <fcntl.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/pipeline/multi_robot.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

extern char** environ;

namespace mapfuse::cli {
namespace fs = std::filesystem;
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
  std::string transport = "embedded";
  double timeout_s = 1800.0;  ///< grpc: the processes are killed after this long
  std::string out = "out/bench_live";
  JsonOption json;  ///< --json [FILE] (docs/cli.md)
};

/// What a run gives the figures, whichever transport ran it.
struct LiveRun {
  nlohmann::json live;    ///< the server's <out>/live/report.json `live` section
  nlohmann::json robots;  ///< per robot, its runner's report (frames read, dropped, links)
  double robots_s = 0.0;  ///< the robots' wall time
  double ate_m = 0.0;     ///< final joint ATE (group 1)
};

nlohmann::json readJson(const fs::path& p) {
  try {
    return nlohmann::json::parse(readFile(p.string()));
  } catch (const nlohmann::json::exception& e) {
    throw IoError(p.string() + ": not JSON (" + e.what() + ")");
  }
}

/// The server's figures: the live section of its final report (written after the final version,
/// so it counts that version's publication too) and the final joint ATE.
void readServer(const std::string& out, LiveRun& r) {
  const nlohmann::json report = readJson(fs::path(out) / "report.json");
  r.live = report.at("live");
  r.ate_m = report.value("/accuracy/group1/ate_joint/translation_m/rmse"_json_pointer, 0.0);
}

LiveRun runEmbedded(const LiveBenchArgs& a, Context& ctx, const std::vector<std::string>& sets) {
  const Config cfg = Config::load(a.pipeline, sets);
  RunOptions o;
  o.out_dir = a.out;
  o.progress = false;
  const RunSummary s = runPipeline(cfg, ctx.registry, o);
  LiveRun r;
  readServer(a.out, r);
  r.robots = s.report["robots"];
  r.robots_s = s.report.value("robots_wall_time_s", 0.0);
  return r;
}

// --- Over gRPC: `mapfuse serve` and `mapfuse agent`s as processes ---------------------------

/// A child process, its stdout and stderr into `log`; killed when dropped while it runs.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::string& log) : name_(args.at(1)) {
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&files, 1, 2);
    std::vector<char*> argv;
    for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
    argv.push_back(nullptr);
    const int err = posix_spawn(&pid_, argv[0], &files, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&files);
    if (err != 0) throw IoError("cannot start " + args[0] + " " + name_ + ": " + strerror(err));
    start_ = std::chrono::steady_clock::now();
  }
  ~Child() {
    if (running()) ::kill(pid_, SIGKILL);
    if (pid_ > 0 && !exited_) ::waitpid(pid_, nullptr, 0);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Whether it still runs (reaps it once it has exited).
  bool running() {
    if (exited_ || pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) != pid_) return true;
    exited_ = true;
    status_ = status;
    wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    return false;
  }
  bool ok() const { return exited_ && WIFEXITED(status_) && WEXITSTATUS(status_) == 0; }
  double wallSeconds() const { return wall_s_; }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = 0;
  double wall_s_ = 0.0;
  std::chrono::steady_clock::time_point start_;
};

/// A free TCP port on loopback (the kernel's pick, released for the child to bind).
int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw IoError("no socket for a free port");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  ::close(fd);
  if (port == 0) throw IoError("no free port on 127.0.0.1");
  return port;
}

/// Waits for every child to exit (the first to fail ends the wait), at most `timeout_s`.
void waitAll(std::vector<std::unique_ptr<Child>>& children, double timeout_s,
             const std::string& logs) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    bool any = false;
    for (auto& c : children) {
      if (c->running()) {
        any = true;
      } else if (!c->ok()) {
        throw IoError("mapfuse " + c->name() + " failed: see its log in " + logs);
      }
    }
    if (!any) return;
    if (std::chrono::steady_clock::now() > end)
      throw IoError("the live run over gRPC took longer than " + std::to_string(timeout_s) +
                    " s: see the logs in " + logs);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

/// A simulated pipeline's scene rendered into <out>/sim by `mapfuse simulate` (as `mapfuse run`
/// renders it, under the same cache key: a rendering of the same scene is reused), for the
/// agents' --sim-dir.
std::string renderScene(const PipelineSpec& spec, const std::string& bin, const std::string& out,
                        const fs::path& log) {
  const fs::path dir = fs::path(out) / "sim";
  const std::string key = simulationCacheKey(spec.simulate);
  const fs::path key_file = dir / "rendering.key";
  if (fs::is_regular_file(key_file) && readFile(key_file.string()) == key) return dir.string();
  std::vector<std::string> args = {bin, "simulate", spec.simulate.scene, "--out", dir.string()};
  if (spec.simulate.frames > 0)
    args.insert(args.end(), {"--frames", std::to_string(spec.simulate.frames)});
  for (const auto& s : spec.simulate.sets) args.insert(args.end(), {"--set", s});
  std::vector<std::unique_ptr<Child>> render;
  render.push_back(std::make_unique<Child>(args, log.string()));
  waitAll(render, 3600.0, log.string());
  writeFileAtomically(key_file.string(), key);
  return dir.string();
}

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
    const fs::path certs = work / "certs";
    return {"--tls-ca",   (certs / "ca.pem").string(),
            "--tls-cert", (certs / (who + ".pem")).string(),
            "--tls-key",  (certs / (who + ".key")).string()};
  }
};

std::unique_ptr<Child> startServer(const NetRun& n, const LiveBenchArgs& a, std::size_t robots) {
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
  return std::make_unique<Child>(args, n.log("server").string());
}

std::unique_ptr<Child> startAgent(const NetRun& n, const LiveBenchArgs& a, int robot) {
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
                                   "127.0.0.1:" + std::to_string(n.robot_ports.at(robot)),
                                   "--peers",
                                   peers,
                                   "--state",
                                   n.state(robot).string()};
  if (!n.sim_dir.empty()) args.insert(args.end(), {"--sim-dir", n.sim_dir});
  args.insert(args.end(), n.sets.begin(), n.sets.end());
  for (const auto& s : n.tls("robot-" + std::to_string(robot))) args.push_back(s);
  return std::make_unique<Child>(args, n.log("agent" + std::to_string(robot)).string());
}

LiveRun runOverGrpc(const LiveBenchArgs& a, Context& ctx, const std::vector<std::string>& sets) {
  const Config cfg = Config::load(a.pipeline, sets);
  const PipelineSpec spec = parsePipeline(cfg, ctx.registry);
  NetRun n;
  n.bin = fs::read_symlink("/proc/self/exe").string();
  n.work = fs::path(a.out) / "net";
  std::error_code ec;  // nothing of an earlier run is read
  fs::remove_all(n.work, ec);
  fs::remove_all(fs::path(a.out) / "live", ec);
  fs::remove(fs::path(a.out) / "report.json", ec);
  fs::create_directories(n.work);
  if (spec.simulate.enabled()) n.sim_dir = renderScene(spec, n.bin, a.out, n.log("simulate"));
  std::string ids;
  for (const auto& r : spec.robots) {
    ids += (ids.empty() ? "" : ",") + std::to_string(r.id);
    n.robot_ports[r.id] = freePort();
  }
  n.server = "127.0.0.1:" + std::to_string(freePort());
  for (const auto& s : sets) n.sets.insert(n.sets.end(), {"--set", s});
  {
    std::vector<std::unique_ptr<Child>> certs;
    certs.push_back(std::make_unique<Child>(
        std::vector<std::string>{n.bin, "certs", "--out", (n.work / "certs").string(), "--robots",
                                 ids},
        n.log("certs").string()));
    waitAll(certs, 60.0, n.work.string());
  }
  std::vector<std::unique_ptr<Child>> children;
  children.push_back(startServer(n, a, spec.robots.size()));
  for (const auto& r : spec.robots) children.push_back(startAgent(n, a, r.id));
  waitAll(children, a.timeout_s, n.work.string());
  LiveRun run;
  readServer(a.out, run);
  run.robots = nlohmann::json::array();
  for (const auto& r : spec.robots)
    run.robots.push_back(readJson(n.state(r.id) / "agent_report.json"));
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

nlohmann::json figures(const LiveBenchArgs& a, const LiveRun& r) {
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

double num(const nlohmann::json& j, const char* key) {
  return j.value(key, 0.0);
}

void printLatency(const nlohmann::json& j) {
  const auto s = [](const nlohmann::json& t, const char* k) { return t.value(k, 0.0) / 1e3; };
  const nlohmann::json& in = j["latency_in_group_ms"];
  const nlohmann::json& before = j["latency_before_first_link_ms"];
  std::printf(
      "  keyframe made -> its points in the fused map, robot in the group already (%d keyframes): "
      "p50 %.2f s, p95 %.2f s, max %.2f s\n",
      in.value("count", 0), s(in, "p50_ms"), s(in, "p95_ms"), s(in, "max_ms"));
  std::printf(
      "  made before their robot's first link (%d keyframes): in the map %.2f s (p50) to %.2f s "
      "(max) after they were made, waiting for the robots to meet\n",
      before.value("count", 0), s(before, "p50_ms"), s(before, "max_ms"));
  std::printf(
      "  all keyframes: p50 %.2f s, p95 %.2f s; in a published live folder: p50 %.2f s, "
      "p95 %.2f s\n",
      num(j, "latency_p50_ms") / 1e3, num(j, "latency_p95_ms") / 1e3,
      num(j, "publish_latency_p50_ms") / 1e3, num(j, "publish_latency_p95_ms") / 1e3);
  const auto& parts = j["latency_parts_ms"];
  const auto q = [&](const char* part, const char* stat) {
    return parts.value(part, nlohmann::json::object()).value(stat, 0.0) / 1e3;
  };
  std::printf(
      "  latency parts p50/p95: arrival %.2f/%.2f s, queue %.2f/%.2f s, mapping round %.2f/%.2f s; "
      "in the group, the server thread's CPU from arrival to mapping %.2f/%.2f s\n",
      q("arrival", "median_ms"), q("arrival", "p95_ms"), q("queue", "median_ms"),
      q("queue", "p95_ms"), q("round", "median_ms"), q("round", "p95_ms"),
      q("in_group_server_cpu", "median_ms"), q("in_group_server_cpu", "p95_ms"));
}

void printStages(const nlohmann::json& j) {
  for (const char* key : {"round_ms", "publish_ms"}) {
    std::printf("  %s (wall, p50/p95 ms):", key);
    for (const auto& [stage, t] : j[key].items())
      std::printf(" %s %.0f/%.0f (x%d)", stage.c_str(), t.value("median_ms", 0.0),
                  t.value("p95_ms", 0.0), t.value("count", 0));
    std::printf("\n");
  }
  std::printf("  server CPU by stage (s):");
  for (const auto& [stage, cpu] : j["server_thread_cpu_s_by_stage"].items())
    std::printf(" %s %.2f", stage.c_str(), cpu.get<double>());
  std::printf("\n");
}

void print(const nlohmann::json& j) {
  std::printf("live %s at %.2fx over %s: %zu robots, %d keyframes in %.1f s\n",
              j["pipeline"].get<std::string>().c_str(), num(j, "speed"),
              j["transport"].get<std::string>().c_str(), j["robots"].get<std::size_t>(),
              j["keyframes"].get<int>(), num(j, "robots_wall_time_s"));
  printLatency(j);
  std::printf(
      "  server CPU (its thread and the publisher's): %.1f ms per keyframe, %.1f %% of one "
      "core per robot\n",
      num(j, "server_cpu_ms_per_keyframe"), num(j, "server_cpu_percent_of_a_core_per_robot"));
  std::printf(
      "  stream: %.1f kB per keyframe (graph deltas %.1f kB of it); frames dropped by the "
      "robots: %d\n",
      num(j, "bytes_per_keyframe") / 1e3, num(j, "graph_bytes_per_keyframe") / 1e3,
      j["frames_dropped"].get<int>());
  std::printf(
      "  %d live fusions (%d warm-started, %d regrouped), %d keyframe integrations (%d of them "
      "re-integrations), %d map rebuilds; final joint ATE %.4f m\n",
      j["fusions"].get<int>(), j["warm_fusions"].get<int>(), j["regroupings"].get<int>(),
      j["map_integrations"].get<int>(), j["map_reintegrations"].get<int>(),
      j["map_rebuilds"].get<int>(), num(j, "ate_joint_rmse_m"));
  printStages(j);
  for (const auto& r : j["per_robot"])
    std::printf("  %s: %d frames read, %d dropped, %d links\n",
                r["name"].get<std::string>().c_str(), r["frames_read"].get<int>(),
                r["frames_dropped"].get<int>(), r["links_found"].get<int>());
  std::printf("  load average before: %s, after: %s\n",
              j["load_average_before"].get<std::string>().c_str(),
              j["load_average_after"].get<std::string>().c_str());
}

void run(const LiveBenchArgs& a, Context& ctx) {
  if (a.transport != "embedded" && a.transport != "grpc")
    throw ConfigError("--transport: embedded or grpc (got '" + a.transport + "')");
  std::vector<std::string> sets = {"fusion.mode=live", "playback.speed=" + std::to_string(a.speed),
                                   "outputs.snapshots=[]"};
  if (a.period_s >= 0) sets.push_back("fusion.live.period_s=" + std::to_string(a.period_s));
  sets.insert(sets.end(), a.overrides.begin(), a.overrides.end());
  const std::string load_before = loadAverage();
  const LiveRun r = a.transport == "grpc" ? runOverGrpc(a, ctx, sets) : runEmbedded(a, ctx, sets);
  nlohmann::json j = figures(a, r);
  j["load_average_before"] = load_before;
  j["load_average_after"] = loadAverage();
  if (!a.json.target().empty()) {
    writeOutput(a.json.target(), j.dump(2) + "\n");
    if (a.json.toStdout()) return;
  }
  print(j);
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
  cmd->add_option("--transport", a->transport,
                  "embedded: robots and server in this process; grpc: mapfuse serve and one "
                  "mapfuse agent per robot, separate processes over loopback with mutual TLS")
      ->capture_default_str();
  cmd->add_option("--timeout", a->timeout_s, "grpc: stop the processes after this long (s)")
      ->capture_default_str();
  cmd->add_option("--out,-o", a->out, "Output folder")->capture_default_str();
  a->json.add(*cmd);
  cmd->callback([a, &ctx] { run(*a, ctx); });
}

}  // namespace mapfuse::cli
