#include "mapfuse/bench/badlink.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <thread>

#include "mapfuse/bench/process.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/net/credentials.hpp"
#include "mapfuse/pipeline/pipeline.hpp"

namespace mapfuse::bench {
namespace fs = std::filesystem;
namespace {

nlohmann::json runClean(const BadLinkOptions& a, const std::vector<std::string>& sets,
                        const fs::path& dir) {
  std::vector<std::string> args = {"run", a.pipeline, "--out", (dir / "clean").string(),
                                   "--no-progress"};
  for (const auto& s : sets) args.insert(args.end(), {"--set", s});
  const auto start = std::chrono::steady_clock::now();
  args.insert(args.begin(), selfExe());
  Child run(args, dir / "clean.log");
  if (run.wait() != 0)
    throw IoError("bench badlink: the clean run failed (see " + (dir / "clean.log").string() + ")");
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return badLinkRunFigures("clean", dir / "clean", wall, {});
}

/// The loopback ports of one run: the server's, and per robot its peer service and the two
/// proxies in front of the server and of that peer service.
struct Ports {
  int server = 0;
  std::map<int, int> peer, to_server, to_peer;
};

Ports choosePorts(const std::vector<int>& robots) {
  Ports p;
  p.server = freePort();
  for (int r : robots) {
    p.peer[r] = freePort();
    p.to_server[r] = freePort();
    p.to_peer[r] = freePort();
  }
  return p;
}

std::string proxyExe() {
  const std::string exe = (fs::path(selfExe()).parent_path() / "mapfuse_test_proxy").string();
  if (!fs::exists(exe))
    throw UnavailableError("bench badlink: " + exe +
                           " not found (built with the tests: MAPFUSE_BUILD_TESTS=ON)");
  return exe;
}

/// Every link through its own proxy, each with one outage, staggered by 5 s.
std::vector<std::unique_ptr<Child>> startProxies(const BadLinkOptions& a,
                                                 const std::vector<int>& robots, const Ports& ports,
                                                 const fs::path& w) {
  const std::string proxy_exe = proxyExe();
  std::vector<std::unique_ptr<Child>> procs;
  int k = 0;
  const auto proxy = [&](int listen, int target, const std::string& log) {
    const double start = a.outage_at_s + 5.0 * k++;
    char outage[64];
    std::snprintf(outage, sizeof outage, "%.1f:%.1f", start, start + a.outage_s);
    procs.push_back(std::make_unique<Child>(
        std::vector<std::string>{proxy_exe, "--target", loopback(target), "--listen",
                                 std::to_string(listen), "--latency-ms",
                                 std::to_string(a.latency_ms), "--kbps",
                                 std::to_string(a.link_kbps), "--outage", outage},
        w / log));
  };
  for (int r : robots)
    proxy(ports.to_server.at(r), ports.server, "proxy_server_" + std::to_string(r) + ".log");
  for (int r : robots)
    proxy(ports.to_peer.at(r), ports.peer.at(r), "proxy_peer_" + std::to_string(r) + ".log");
  return procs;
}

std::vector<std::string> serveArgs(const BadLinkOptions& a, const std::vector<std::string>& sets,
                                   std::size_t robots, const Ports& ports, const fs::path& w) {
  std::vector<std::string> serve = {selfExe(),
                                    "serve",
                                    "--listen",
                                    loopback(ports.server),
                                    "--store",
                                    (w / "store").string(),
                                    "--robots",
                                    std::to_string(robots),
                                    "--pipeline",
                                    a.pipeline,
                                    "--out",
                                    (w / "out").string(),
                                    "--exit-after-fuse"};
  for (const auto& s : sets) serve.insert(serve.end(), {"--set", s});
  for (const auto& t : tlsArgs(w / "certs", "server")) serve.push_back(t);
  return serve;
}

/// Robot r's agent: to the server and to its peers through their proxies.
std::vector<std::string> agentArgs(const BadLinkOptions& a, const std::vector<std::string>& sets,
                                   const std::vector<int>& robots, int r, const Ports& ports,
                                   const fs::path& w, double cap_kbps) {
  std::vector<std::string> args = {selfExe(),
                                   "agent",
                                   a.pipeline,
                                   "--robot",
                                   std::to_string(r),
                                   "--server",
                                   loopback(ports.to_server.at(r)),
                                   "--listen",
                                   loopback(ports.peer.at(r)),
                                   "--state",
                                   (w / ("state" + std::to_string(r))).string(),
                                   "--max-upload-kbps",
                                   std::to_string(cap_kbps)};
  std::string peers;
  for (int p : robots)
    if (p != r)
      peers += (peers.empty() ? "" : ",") + std::to_string(p) + "=" + loopback(ports.to_peer.at(p));
  if (!peers.empty()) args.insert(args.end(), {"--peers", peers});
  for (const auto& s : sets) args.insert(args.end(), {"--set", s});
  for (const auto& t : tlsArgs(w / "certs", "robot-" + std::to_string(r))) args.push_back(t);
  return args;
}

nlohmann::json runBadLink(const BadLinkOptions& a, const std::vector<std::string>& sets,
                          const std::vector<int>& robots, const fs::path& dir,
                          const std::string& name, double cap_kbps) {
  const fs::path w = dir / name;
  fs::remove_all(w);
  fs::create_directories(w);
  proxyExe();  // refused before the certificates are made
  net::createDeploymentCertificates(w / "certs", robots);
  const Ports ports = choosePorts(robots);
  const std::vector<std::unique_ptr<Child>> proxies = startProxies(a, robots, ports, w);
  const auto start = std::chrono::steady_clock::now();
  Child server(serveArgs(a, sets, robots.size(), ports, w), w / "server.log");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  std::vector<std::unique_ptr<Child>> agents;
  std::vector<fs::path> reports;
  for (int r : robots) {
    agents.push_back(std::make_unique<Child>(agentArgs(a, sets, robots, r, ports, w, cap_kbps),
                                             w / ("agent" + std::to_string(r) + ".log")));
    reports.push_back(w / ("state" + std::to_string(r)) / "agent_report.json");
  }
  for (auto& agent : agents)
    if (agent->wait() != 0) logger().warn("bench badlink: an agent failed (see {})", w.string());
  if (server.wait() != 0)
    throw IoError("bench badlink: the server failed (see " + (w / "server.log").string() + ")");
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return badLinkRunFigures(name, w / "out", wall, reports);
}

}  // namespace

/// One run's figures from its report.json (and the agents' reports).
nlohmann::json badLinkRunFigures(const std::string& name, const fs::path& dir, double wall_s,
                                 const std::vector<fs::path>& agent_reports) {
  const nlohmann::json r = readJsonFile(dir / "report.json");
  nlohmann::json j = {{"run", name},
                      {"wall_s", wall_s},
                      {"ate_joint_m", jointAte(r)},
                      {"map_keyframes", r.at("map").value("frames_integrated", 0)},
                      {"map_points", r.at("map").value("points", 0)}};
  std::vector<double> catch_up;
  std::size_t degraded = 0, bytes = 0, saved = 0, refined = 0;
  for (const auto& a : agent_reports) {
    if (!fs::exists(a)) continue;
    const nlohmann::json ar = readJsonFile(a);
    if (!ar.contains("live_upload")) continue;
    const auto& lu = ar["live_upload"];
    for (double c : lu.value("catch_up_s", std::vector<double>{})) catch_up.push_back(c);
    degraded += lu.value("keyframes_degraded", std::size_t{0});
    saved += lu.value("degraded_bytes_saved", std::size_t{0});
    refined += lu.value("keyframes_refined", std::size_t{0});
    bytes += lu.value("payload_bytes_sent", std::size_t{0});
  }
  if (!agent_reports.empty()) {
    j["catch_up_s"] = catch_up;
    j["catch_up_max_s"] =
        catch_up.empty() ? 0.0 : *std::max_element(catch_up.begin(), catch_up.end());
    j["log_payload_bytes"] = bytes;
    j["keyframes_degraded"] = degraded;
    j["degraded_bytes_saved"] = saved;
    j["keyframes_refined"] = refined;
  }
  return j;
}

void compareToClean(nlohmann::json& runs) {
  const double clean_ate = runs[0]["ate_joint_m"].get<double>();
  const double clean_kf = runs[0]["map_keyframes"].get<double>();
  const double clean_points = runs[0]["map_points"].get<double>();
  for (auto& r : runs) {
    r["ate_minus_clean_mm"] = 1e3 * (r["ate_joint_m"].get<double>() - clean_ate);
    r["keyframes_vs_clean"] = clean_kf > 0 ? r["map_keyframes"].get<double>() / clean_kf : 0.0;
    r["points_vs_clean"] = clean_points > 0 ? r["map_points"].get<double>() / clean_points : 0.0;
  }
}

std::string badLinkTable(const nlohmann::json& j) {
  std::ostringstream os;
  {
    os << "bench badlink: " << j["pipeline"].get<std::string>() << ", every link "
       << j["latency_ms"].get<double>() << " ms, " << j["link_kbps"].get<double>()
       << " kbit/s, one " << j["outage_s"].get<double>() << " s outage each\n";
    char line[256];
    std::snprintf(line, sizeof line, "%-8s %8s %10s %9s %10s %9s %10s %11s %9s\n", "run", "wall_s",
                  "ATE_m", "dATE_mm", "keyframes", "kf_vs", "points", "catchup_max", "degraded");
    os << line;
    for (const auto& r : j["runs"]) {
      std::snprintf(line, sizeof line, "%-8s %8.1f %10.4f %9.2f %10d %9.3f %10d %11.1f %9d\n",
                    r["run"].get<std::string>().c_str(), r["wall_s"].get<double>(),
                    r["ate_joint_m"].get<double>(), r["ate_minus_clean_mm"].get<double>(),
                    r["map_keyframes"].get<int>(), r["keyframes_vs_clean"].get<double>(),
                    r["map_points"].get<int>(), r.value("catch_up_max_s", 0.0),
                    r.value("keyframes_degraded", 0));
      os << line;
    }
  }
  return os.str();
}

BenchReport runBadLinkBench(const BadLinkOptions& a, PluginRegistry& registry) {
  const Config cfg = Config::load(a.pipeline, a.overrides);
  const PipelineSpec spec = parsePipeline(cfg, registry);
  std::vector<int> robots;
  for (const auto& r : spec.robots) robots.push_back(r.id);
  std::vector<std::string> sets = {"fusion.mode=live", "outputs.snapshots=[]",
                                   "playback.speed=" + std::to_string(a.speed)};
  sets.insert(sets.end(), a.overrides.begin(), a.overrides.end());
  const fs::path dir = a.out;
  fs::create_directories(dir);
  nlohmann::json runs = nlohmann::json::array();
  logger().info("bench badlink: clean live run (embedded)");
  runs.push_back(runClean(a, sets, dir));
  logger().info("bench badlink: serve + agents through the proxies");
  runs.push_back(runBadLink(a, sets, robots, dir, "badlink", 0));
  if (a.cap_kbps > 0) {
    logger().info("bench badlink: the same with an upload budget of {} kbit/s", a.cap_kbps);
    runs.push_back(runBadLink(a, sets, robots, dir, "capped", a.cap_kbps));
  }
  compareToClean(runs);
  nlohmann::json j = {{"pipeline", a.pipeline},
                      {"latency_ms", a.latency_ms},
                      {"link_kbps", a.link_kbps},
                      {"outage_s", a.outage_s},
                      {"outage_at_s", a.outage_at_s},
                      {"cap_kbps", a.cap_kbps},
                      {"speed", a.speed},
                      {"runs", runs}};
  return {j, badLinkTable(j)};
}

}  // namespace mapfuse::bench
