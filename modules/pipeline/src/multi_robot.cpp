// The embedded multi-robot run and the server side (paper §III.C–D): robots as threads talking
// through an InProcessTransport, then the fuser, the maps at the fused poses, and the outputs.
#include "mapfuse/pipeline/multi_robot.hpp"
#include "mapfuse/pipeline/simulated_robot.hpp"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "mapfuse/core/atomic_file.hpp"
#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/eval/trajectory_eval.hpp"
#include "mapfuse/graph/optimizer.hpp"
#include "mapfuse/io/exporter.hpp"
#include "mapfuse/io/g2o.hpp"
#include "mapfuse/io/trajectory_io.hpp"
#include "mapfuse/mapping/mapper.hpp"
#include "mapfuse/pipeline/fusion_session.hpp"
#include "mapfuse/pipeline/live_fusion.hpp"
#include "mapfuse/pipeline/output_writer.hpp"
#include "mapfuse/pipeline/provenance.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/refiner.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "robot_bodies.hpp"
#include "threads.hpp"
#if MAPFUSE_HAVE_DETECTION
#include "mapfuse/detection/detector.hpp"
#endif
#if MAPFUSE_HAVE_SIM
#include "mapfuse/sim/scene.hpp"
#include "mapfuse/sim/simulator.hpp"
#endif

namespace mapfuse {
namespace fs = std::filesystem;

codec::KeyframeCodecOptions parseCodecOptions(const Config& cfg, const YAML::Node& node) {
  return codec::parseCodecOptions(cfg, node);
}

void validateMultiRobot(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec) {
  parseParams<LinkExchangeParams>(cfg, spec.links, "links");
  parseCodecOptions(cfg, spec.codec);
  parseParams<LiveFusionParams>(cfg, spec.fusion.live, "fusion.live");
  for (const auto& r : spec.robots) {
    registry.of<KeypointRegistration>().create(cfg, r.slam.keypoints);
    registry.of<Refiner>().create(cfg, r.slam.refiner);
  }
  if (!spec.detector.type.empty()) {
#if MAPFUSE_HAVE_DETECTION
    registry.of<Detector>().create(cfg, spec.detector);
#else
    throw UnavailableError(cfg.file() + ": this build has no detection module");
#endif
  }
  registry.of<fusion::Fuser>().create(cfg, spec.fusion.fuser);
  registry.of<graph::Optimizer>().create(cfg, spec.fusion.optimizer);
  if (!spec.fusion.refiner.type.empty()) registry.of<Refiner>().create(cfg, spec.fusion.refiner);
  carveSetup(cfg, spec);
}

namespace {

std::uint64_t fnv1a(const std::string& s, std::uint64_t h = 1469598103934665603ULL) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

}  // namespace

std::string simulationCacheKey(const SimulateSpec& s, int renderer_version) {
#if MAPFUSE_HAVE_SIM
  if (renderer_version < 0) renderer_version = sim::kRendererVersion;
#endif
  std::string key = "mapfuse-sim-v" + std::to_string(renderer_version) + "\n" + readFile(s.scene) +
                    "\nframes=" + std::to_string(s.frames);
  for (const auto& set : s.sets) key += "\nset " + set;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a(key)));
  return hex;
}

std::string simulationDir(const PipelineSpec& spec, const std::string& out_dir) {
  return spec.simulate.cache_dir.empty() ? (fs::path(out_dir) / "sim").string()
                                         : spec.simulate.cache_dir;
}

void renderSimulation(const PipelineSpec& spec, const std::string& dir) {
#if MAPFUSE_HAVE_SIM
  const SimulateSpec& s = spec.simulate;
  const std::string hex = simulationCacheKey(s);
  const fs::path key_file = fs::path(dir) / "rendering.key";
  bool cached = fs::is_regular_file(key_file) && readFile(key_file.string()) == hex;
  for (const auto& r : spec.robots)
    if (r.grabber.type.empty()) cached = cached && fs::is_directory(fs::path(dir) / r.name);
  if (cached) {
    logger().info("simulate: reusing the rendering of {} in {}", s.scene, dir);
    return;
  }
  std::error_code ec;
  fs::remove(key_file, ec);
  logger().info("simulate: rendering {} into {} (kept for later runs)", s.scene, dir);
  sim::SimulateOptions o;
  o.out_dir = dir;
  o.frames = s.frames;
  sim::simulate(sim::loadScene(s.scene, s.sets), o);
  writeFileAtomically(key_file.string(), hex);
#else
  (void)spec;
  (void)dir;
  throw UnavailableError("this build has no simulator");
#endif
}

namespace {

/// A robot's part of report.json `robots`: its own report, what it sent and uploaded.
nlohmann::json robotReport(const RobotRunner& r, const fusion::TrafficStats& traffic) {
  nlohmann::json j = r.report();
  nlohmann::json bytes = nlohmann::json::object();
  if (auto it = traffic.by_robot.find(r.id()); it != traffic.by_robot.end())
    for (const auto& [kind, c] : it->second)
      bytes[kind] = {{"messages", c.messages}, {"bytes", c.bytes}};
  j["bytes_sent"] = bytes;
  j["keyframes_uploaded"] = r.keyframesUploaded();
  j["bytes_per_keyframe"] = r.keyframesUploaded() == 0
                                ? 0.0
                                : static_cast<double>(r.keyframeBytesUploaded()) /
                                      static_cast<double>(r.keyframesUploaded());
  j["links_uploaded"] = r.upload().map.links.size();
  return j;
}

}  // namespace

namespace {

/// A simulated pipeline's scene rendered (or reused) and its robots reading the rendering;
/// report.json's `simulation` section (null when the pipeline simulates nothing).
nlohmann::json prepareSimulation(const Config& cfg, PipelineSpec& spec,
                                 const std::string& out_dir) {
  if (!spec.simulate.enabled()) return nullptr;
  const std::string dir = simulationDir(spec, out_dir);
  const auto start = std::chrono::steady_clock::now();
  renderSimulation(spec, dir);
  nlohmann::json sim_report = {
      {"scene", spec.simulate.scene}, {"folder", dir}, {"seconds", msSince(start) / 1e3}};
  for (auto& r : spec.robots)
    if (r.grabber.type.empty()) {
      r.grabber = simulatedGrabber(cfg, fs::path(dir) / r.name, r.name + ".grabber");
      r.simulated = true;
    }
  return sim_report;
}

/// Snapshots need a display: refused before the robots run, not after.
void checkSnapshotsCanRender(const PipelineSpec& spec) {
  if (spec.outputs.snapshots.empty()) return;
  const std::string why = render::offscreenUnavailableReason();
  if (!why.empty())
    throw render::NoDisplayError(why + "; or skip the snapshots with --set outputs.snapshots=[]");
}

/// What the server and the report keep of the robots once they have run.
struct RobotsRun {
  std::map<int, Trajectory> ground_truth;
  nlohmann::json reports = nlohmann::json::array();
  fusion::TrafficStats traffic;
  double seconds = 0.0;
};

/// One thread per robot. The answers robots give each other depend only on the requester's
/// time (multi_robot.hpp), so the result does not depend on how the threads are scheduled.
/// Then the robots go: their SLAM state (every keyframe's features and refiner frame) is of no
/// use to the server, whose final steps get that memory. Every message they sent is in the
/// traffic by then.
RobotsRun runRobots(std::vector<std::unique_ptr<RobotRunner>> robots,
                    const fusion::InProcessTransport& transport, bool progress) {
  RobotsRun run;
  const auto start = std::chrono::steady_clock::now();
  runEachOnThread(robots.size(), [&](std::size_t i) { robots[i]->run(progress); });
  run.seconds = msSince(start) / 1e3;
  for (const auto& r : robots)
    if (!r->groundTruth().empty()) run.ground_truth[r->id()] = r->groundTruth();
  run.traffic = transport.traffic();
  for (const auto& r : robots) run.reports.push_back(robotReport(*r, run.traffic));
  robots.clear();
  return run;
}

/// The session gets what the robots sent: live, every entry is in it already and the final
/// fusion finishes the live state; in batch, their uploads.
void handOverToSession(LiveFusion* live, fusion::InProcessTransport& transport,
                       FusionSession& session) {
  if (live) {
    live->finish();
    transport.setStreamSink(nullptr);
    transport.takeUploads();
  } else {
    for (auto& u : transport.takeUploads()) session.addUpload(std::move(u));
  }
}

}  // namespace

RunSummary runMultiRobot(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec_in,
                         const RunOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  PipelineSpec spec = spec_in;
  const nlohmann::json sim_report = prepareSimulation(cfg, spec, options.out_dir);
  checkSnapshotsCanRender(spec);

  fusion::InProcessTransport transport;
  std::vector<std::unique_ptr<RobotRunner>> robots;
  for (const auto& r : spec.robots)
    robots.push_back(std::make_unique<RobotRunner>(cfg, registry, spec, r.id, transport));
  // The server side: one fusion session. Live, it is fed the robots' streams while they run.
  OutputWriter out(options.out_dir);
  FusionSession session(cfg, registry, spec);
  std::unique_ptr<LiveFusion> live;
  if (spec.fusion.mode == FusionMode::kLive) {
    live = std::make_unique<LiveFusion>(
        session, parseParams<LiveFusionParams>(cfg, spec.fusion.live, "fusion.live"),
        options.out_dir);
    transport.setStreamSink(live.get());
    transport.keepUploadedKeyframes(false);  // the session has them from the stream
  }

  RobotsRun run = runRobots(std::move(robots), transport, options.progress);
  handOverToSession(live.get(), transport, session);
  session.setGroundTruth(run.ground_truth);
  FusionOutputs f = finishFusion(session, out);
  if (live) live->publishFinal();

  RunSummary summary;
  nlohmann::json& report = summary.report;
  report = f.report;
  report["fusion"]["mode"] = live ? "live" : "batch";
  if (live) report["live"] = live->report();
  report["provenance"] = runProvenance(cfg, registry, options.overrides);
  for (auto& j : run.reports) report["robots"].push_back(std::move(j));
  report["bytes_total"] = run.traffic.totalBytes();
  if (!sim_report.is_null()) report["simulation"] = sim_report;
  report["robots_wall_time_s"] = run.seconds;
  report["memory"] = eval::peakMemoryJson();
  report["wall_time_s"] = msSince(wall_start) / 1e3;
  out.writeReport(report);
  summary.outputs = out.files();
  return summary;
}

}  // namespace mapfuse
