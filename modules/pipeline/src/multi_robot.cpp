// The embedded multi-robot run and the server side (paper §III.C–D): robots as threads talking
// through an InProcessTransport, then the fuser, the maps at the fused poses, and the outputs.
#include "mapfuse/pipeline/multi_robot.hpp"

#include <chrono>
#include <cstdio>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "map_scene.hpp"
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
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/refiner.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "robot_bodies.hpp"
#if MAPFUSE_HAVE_DETECTION
#include "mapfuse/detection/detector.hpp"
#endif
#if MAPFUSE_HAVE_SIM
#include "mapfuse/sim/scene.hpp"
#include "mapfuse/sim/simulator.hpp"
#endif

namespace mapfuse {
namespace fs = std::filesystem;

namespace {
// Runs task(0) … task(n-1) on one thread each, waits for all, then rethrows the first error (by
// index, so which error is reported does not depend on scheduling).
template <class Task>
void runEachOnThread(std::size_t n, Task&& task) {
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> threads;
  threads.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    threads.emplace_back([&, i] {
      try {
        task(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    });
  for (auto& th : threads) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}
}  // namespace

io::KeyframeCodecOptions parseCodecOptions(const Config& cfg, const YAML::Node& node) {
  io::KeyframeCodecOptions o;
  if (!node || node.IsNull()) return o;
  checkKeys(cfg, node, {"depth", "color", "jpeg_quality", "threads"}, "codec");
  try {
    if (node["depth"]) o.depth_codec = node["depth"].as<std::string>();
    if (node["color"]) o.color_codec = node["color"].as<std::string>();
    if (node["jpeg_quality"]) o.jpeg_quality = node["jpeg_quality"].as<int>();
    if (node["threads"]) o.threads = node["threads"].as<int>();
  } catch (const YAML::BadConversion& e) {
    throw ConfigError(cfg.file() + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": wrong type in codec: " + e.msg);
  }
  if (const std::string why = o.validate(); !why.empty())
    throw ConfigError(cfg.where(node) + ": codec: " + why);
  return o;
}

void validateMultiRobot(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec) {
  parseParams<LinkExchangeParams>(cfg, spec.links, "links");
  parseCodecOptions(cfg, spec.codec);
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

/// CPU time of the whole process (every thread), seconds. On the server side of an embedded run the
/// robots' threads have ended, so a stage's difference is the server's CPU for that stage.
double processCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Process CPU seconds spent by each server stage (beside the wall times of StageTimes).
struct CpuStages {
  std::map<std::string, double> s;
  struct Scope {
    double& slot;
    double start = processCpuS();
    ~Scope() { slot += processCpuS() - start; }
  };
  Scope operator()(const std::string& stage) { return Scope{s[stage]}; }
};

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

namespace {

/// Renders the pipeline's scene into `dir`, or reuses an earlier rendering of the same scene,
/// overrides and frame count (a key file written last marks a complete rendering).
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

/// Per-robot trajectories with timestamps shifted apart, so one SE(3) alignment of all robots
/// together can be computed by the same ATE code (timestamps of two robots may coincide).
constexpr double kRobotTimeOffset = 1e6;

std::vector<double> rowMajor(const Eigen::Isometry3d& T) {
  std::vector<double> v;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) v.push_back(T.matrix()(r, c));
  return v;
}

nlohmann::json poseError(const Eigen::Isometry3d& est, const Eigen::Isometry3d& truth) {
  const Eigen::Isometry3d d = truth.inverse() * est;
  return {{"translation_m", d.translation().norm()},
          {"rotation_deg", Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI}};
}

}  // namespace

FusionOutputs fuseAndWrite(const Config& cfg, PluginRegistry& registry,
                           std::vector<fusion::RobotUpload> uploads, const RunOptions& options,
                           const std::map<int, Trajectory>& ground_truth_in) {
  const auto wall_start = std::chrono::steady_clock::now();
  const PipelineSpec spec = parsePipeline(cfg, registry);
  if (!spec.fusion.enabled())
    throw ConfigError(cfg.file() + ": the pipeline has no `fusion:` section");
  auto fuser = registry.of<fusion::Fuser>().create(cfg, spec.fusion.fuser);
  fuser->setOptimizer(registry.of<graph::Optimizer>().create(cfg, spec.fusion.optimizer));
  if (!spec.fusion.refiner.type.empty())
    fuser->setRefiner(registry.of<Refiner>().create(cfg, spec.fusion.refiner));
  if (uploads.empty()) throw InputError("fusion: no robot uploaded anything");
  std::sort(uploads.begin(), uploads.end(),
            [](const auto& a, const auto& b) { return a.map.robot_id < b.map.robot_id; });

  FusionOutputs out;
  StageTimes times;
  CpuStages cpu;
  const double cpu_start = processCpuS();
  std::vector<fusion::RobotMap> maps;
  std::map<int, std::string> names;
  {
    // Decoding is per robot and independent: one thread per robot.
    ScopedTimer t(times["decode"]);
    const auto c = cpu("decode");
    maps.resize(uploads.size());
    std::vector<double> decode_ms(uploads.size(), 0.0);
    runEachOnThread(uploads.size(), [&](std::size_t i) {
      fusion::RobotMap m = std::move(uploads[i].map);
      m.keyframes.clear();
      const double cpu0 = threadCpuMs();
      for (const auto& e : uploads[i].keyframes) m.keyframes.push_back(io::decodeKeyframe(e));
      decode_ms[i] = threadCpuMs() - cpu0;
      maps[i] = std::move(m);
    });
    for (std::size_t i = 0; i < maps.size(); ++i)
      if (!maps[i].keyframes.empty())
        out.decode_cpu_ms_per_keyframe[maps[i].robot_id] =
            decode_ms[i] / static_cast<double>(maps[i].keyframes.size());
    for (const auto& m : maps)
      names[m.robot_id] = m.name.empty() ? "robot" + std::to_string(m.robot_id) : m.name;
  }
  {
    const auto start = std::chrono::steady_clock::now();
    const auto c = cpu("fuse");
    out.fusion = fuser->fuse(maps);
    times["fuse"].add(msSince(start));
  }
  const fusion::FusionResult& fr = out.fusion;
  const PoseGraph& g = fr.graph;

  // Every frame follows its keyframe's fused pose.
  for (const auto& m : maps) {
    Trajectory& traj = out.trajectories[m.robot_id];
    for (const auto& f : m.frames)
      if (g.hasNode({m.robot_id, f.keyframe}))
        traj.push_back(
            {f.timestamp_s, g.node({m.robot_id, f.keyframe}).T_world_node * f.T_keyframe_camera});
  }
  // Ground truth: from the uploads' frames, unless given.
  std::map<int, Trajectory> ground_truth = ground_truth_in;
  for (const auto& m : maps)
    if (!ground_truth.count(m.robot_id)) {
      Trajectory gt;
      for (const auto& f : m.frames)
        if (f.has_ground_truth) gt.push_back({f.timestamp_s, f.T_world_camera_gt});
      if (!gt.empty()) ground_truth[m.robot_id] = gt;
    }

  // Robots out of each other's keyframes at their fused poses, before any map is built.
  const nlohmann::json carve_report = carveRobots(cfg, spec, maps, fr, out.trajectories);

  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (!fs::is_directory(options.out_dir))
    throw IoError("cannot create output folder '" + options.out_dir + "'" +
                  (ec ? ": " + ec.message() : ""));
  const auto outPath = [&](const std::string& name) {
    out.outputs.push_back((fs::path(options.out_dir) / name).string());
    return out.outputs.back();
  };

  // Maps: the largest group fused, and every robot alone (in its group's frame).
  std::unique_ptr<Exporter> exporter;
  if (!spec.outputs.map.type.empty())
    exporter = registry.of<Exporter>().create(cfg, spec.outputs.map);
  const std::vector<int> main_group = fr.groups.empty() ? std::vector<int>{} : fr.groups[0].robots;
  PointCloudRGB fused_map;
  std::unique_ptr<Mapper> fused = registry.of<Mapper>().create(cfg, spec.mapper);
  nlohmann::json map_report = nlohmann::json::object();
  {
    // The fused map and each robot's own map are independent: one thread each.
    ScopedTimer t(times["map"]);
    const auto c = cpu("map");
    const auto inMain = [&](int robot) {
      return std::find(main_group.begin(), main_group.end(), robot) != main_group.end();
    };
    const auto integrate = [&](Mapper& mapper, const fusion::RobotMap& m) {
      for (const Keyframe& kf : m.keyframes)
        if (g.hasNode({m.robot_id, kf.index}) && !kf.frame.depth.empty())
          mapper.integrate(kf.frame, g.node({m.robot_id, kf.index}).T_world_node);
    };
    std::vector<std::unique_ptr<Mapper>> alone;
    for (std::size_t i = 0; i < maps.size(); ++i)
      alone.push_back(registry.of<Mapper>().create(cfg, spec.mapper));
    std::vector<PointCloudRGB> clouds(maps.size());
    // A kind that merges (voxel) builds the fused map from the robots' own maps, so every
    // keyframe is integrated once; the others integrate the main group's keyframes again.
    const bool merge = !alone.empty() && fused->canMerge(*alone.front());
    // Task maps.size() is the fused map (when not merged); the others are each robot alone.
    runEachOnThread(maps.size() + (merge ? 0 : 1), [&](std::size_t i) {
      if (i == maps.size()) {
        for (const auto& m : maps)
          if (inMain(m.robot_id)) integrate(*fused, m);
        fused_map = fused->extractPointCloud();
      } else {
        integrate(*alone[i], maps[i]);
        clouds[i] = alone[i]->extractPointCloud();
      }
    });
    if (merge) {
      // The robots' maps are exported already: the first of the main group becomes the fused
      // map and the others merge into it (the same voxels as merging all into an empty map,
      // without a copy of the first).
      bool first = true;
      for (std::size_t i = 0; i < maps.size(); ++i) {
        if (!inMain(maps[i].robot_id)) continue;
        if (first)
          fused = std::move(alone[i]);
        else
          fused->merge(*alone[i]);
        first = false;
      }
      fused_map = fused->extractPointCloud();
    }
    map_report["merged_from_robot_maps"] = merge;
    map_report["carve"] = carve_report;
    for (std::size_t i = 0; i < maps.size(); ++i) {
      const std::string& name = names[maps[i].robot_id];
      if (exporter) exporter->write(clouds[i], outPath("map_" + name + ".ply"));
      map_report["points_" + name] = clouds[i].size();
    }
    if (exporter) exporter->write(fused_map, outPath(spec.outputs.map_file));
    for (const std::string& ext : fused->nativeFormats())  // map.ot, map.bt, map_mesh.ply
      fused->exportNative(outPath(ext == ".ply" ? "map_mesh.ply" : "map" + ext));
    const MapStats st = fused->stats();
    map_report["type"] = spec.mapper.type;
    map_report["points"] = fused_map.size();
    map_report["robots"] = main_group;
    map_report["cells"] = st.cells;
    map_report["frames_integrated"] = st.frames_integrated;
    map_report["memory_bytes"] = st.memory_bytes;
  }

  // Trajectories and graphs.
  std::vector<render::TrajectoryOverlay> overlays;
  for (const auto& m : maps) {
    const std::string& name = names[m.robot_id];
    if (spec.outputs.trajectories)
      io::writeTumTrajectory(out.trajectories[m.robot_id], outPath("trajectory_" + name + ".txt"));
    Trajectory keyframes;
    for (const Keyframe& kf : m.keyframes)
      if (g.hasNode({m.robot_id, kf.index}))
        keyframes.push_back({kf.frame.timestamp_s, g.node({m.robot_id, kf.index}).T_world_node});
    io::writeTumTrajectory(keyframes, outPath("keyframes_" + name + ".txt"));
    io::writeG2o(m.graph, outPath("graph_" + name + ".g2o"));
    if (std::find(main_group.begin(), main_group.end(), m.robot_id) != main_group.end()) {
      render::TrajectoryOverlay o;
      o.poses = out.trajectories[m.robot_id];
      o.color = render::trajectoryColor(static_cast<int>(overlays.size()), false);
      o.label = name;
      overlays.push_back(std::move(o));
    }
  }
  io::G2oWriteOptions gopt;
  gopt.ids = io::G2oIds::kAuto;
  io::writeG2o(g, outPath("graph_fused.g2o"), gopt);

  // Accuracy: each group's robots aligned together, with one SE(3), to the ground truth.
  nlohmann::json accuracy = nlohmann::json::object();
  for (std::size_t gi = 0; gi < fr.groups.size(); ++gi) {
    const auto& group = fr.groups[gi];
    Trajectory est_all, gt_all;
    bool all = true;
    for (std::size_t k = 0; k < group.robots.size(); ++k) {
      const int r = group.robots[k];
      if (!ground_truth.count(r) || out.trajectories[r].size() < 3) {
        all = false;
        continue;
      }
      const double off = kRobotTimeOffset * static_cast<double>(k);
      for (auto p : out.trajectories[r]) est_all.push_back({p.timestamp_s + off, p.T_world_camera});
      for (auto p : ground_truth.at(r)) gt_all.push_back({p.timestamp_s + off, p.T_world_camera});
    }
    if (!all || est_all.size() < 3) continue;
    nlohmann::json ga;
    try {
      const eval::AteResult ate = eval::computeAte(gt_all, est_all);
      ga["ate_joint"] = ate;
    } catch (const InputError& e) {
      ga["ate_joint"] = {{"error", e.what()}};
    }
    // The robots' frames are their first frames' cameras: the truth of T_reference_robot.
    const int ref = group.robots.front();
    for (int r : group.robots) {
      if (r == ref || !ground_truth.count(ref)) continue;
      // The ground-truth pose of a robot's own frame: its first frame with ground truth, moved
      // back by that frame's pose in the robot's own (unfused) graph.
      const auto first = [&](int robot) -> std::optional<Eigen::Isometry3d> {
        for (const auto& m : maps)
          if (m.robot_id == robot)
            for (const auto& f : m.frames)
              if (f.has_ground_truth)
                return f.T_world_camera_gt *
                       (m.graph.node({robot, f.keyframe}).T_world_node * f.T_keyframe_camera)
                           .inverse();
        return std::nullopt;
      };
      // first(robot) = T_gtworld_robotframe: the ground-truth pose of the robot's own frame origin.
      const auto a = first(ref), b = first(r);
      if (!a || !b || !group.T_reference_robot.count(r)) continue;
      const Eigen::Isometry3d truth = a->inverse() * *b;
      ga["T_reference_robot"][names[r]] = {
          {"estimate", rowMajor(group.T_reference_robot.at(r))},
          {"truth", rowMajor(truth)},
          {"error", poseError(group.T_reference_robot.at(r), truth)}};
    }
    accuracy["group" + std::to_string(gi + 1)] = ga;
  }

  for (const auto& view : spec.outputs.snapshots) {
    render::SnapshotOptions so;
    so.view = render::parseView(view);
    so.width_px = spec.outputs.snapshot_width;
    so.height_px = spec.outputs.snapshot_height;
    ScopedTimer t(times["snapshots"]);
    const auto c = cpu("snapshots");
    render::renderSnapshot(snapshotSceneOf(*fused, fused_map), overlays, so,
                           outPath(view + ".png"));
  }

  nlohmann::json& report = out.report;
  report["pipeline"] = spec.name;
  report["config_file"] = cfg.file();
  report["poses"] = "slam";
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& gr : fr.groups) {
    nlohmann::json j{{"robots", gr.robots}};
    for (const auto& [r, T] : gr.T_reference_robot) j["T_reference_robot"][names[r]] = rowMajor(T);
    groups.push_back(j);
  }
  std::size_t accepted = 0;
  nlohmann::json links = nlohmann::json::array();
  for (const auto& d : fr.links) {
    accepted += d.accepted ? 1 : 0;
    links.push_back({{"observer", d.link.observer.str()},
                     {"observed", d.link.observed.str()},
                     {"cue", d.link.cue},
                     {"t_s", d.link.timestamp_s},
                     {"inliers", d.link.inliers},
                     {"rmse_m", d.link.rmse_m},
                     {"accepted", d.accepted},
                     {"reason", d.reason}});
  }
  report["fusion"] = {{"fuser", spec.fusion.fuser.type},
                      {"optimizer", spec.fusion.optimizer.type},
                      {"merged", fr.groups.size() == 1},
                      {"groups", groups},
                      {"order", fr.order},
                      {"links_proposed", fr.links.size()},
                      {"links_accepted", accepted},
                      {"links_rejected", fr.links.size() - accepted},
                      {"links", links},
                      {"optimization",
                       {{"initial_chi2", fr.optimizer.initial.chi2},
                        {"final_chi2", fr.optimizer.final_cost.chi2},
                        {"iterations", fr.optimizer.iterations},
                        {"usable", fr.optimizer.usable},
                        {"reason", fr.optimizer.reason},
                        {"total_ms", fr.optimizer.total_ms}}},
                      {"timing_ms", eval::timingToJson(fr.times)}};
  if (!spec.fusion.refiner.type.empty()) {
    const fusion::RefinementStats& rs = fr.refinement;
    report["fusion"]["refinement"] = {{"refiner", spec.fusion.refiner.type},
                                      {"passes", rs.passes},
                                      {"keyframes", rs.keyframes},
                                      {"pairs_candidates", rs.candidates},
                                      {"pairs_tried", rs.tried},
                                      {"pairs_accepted", rs.accepted},
                                      {"not_converged", rs.not_converged},
                                      {"low_fitness", rs.low_fitness},
                                      {"large_correction", rs.large_correction},
                                      {"large_residual", rs.large_residual},
                                      {"prepare_ms", rs.prepare_ms},
                                      {"pairs_ms", rs.pairs_ms},
                                      {"register_ms", rs.register_ms},
                                      {"optimize_ms", rs.optimize_ms}};
  }
  if (fr.groups.size() > 1) {
    std::string msg = "robots were not all merged: groups";
    for (const auto& gr : fr.groups) {
      msg += " [";
      for (std::size_t i = 0; i < gr.robots.size(); ++i)
        msg += (i ? " " : "") + names[gr.robots[i]];
      msg += "]";
    }
    report["fusion"]["unmerged"] = msg;
    logger().warn("{}", msg);
  }
  report["accuracy"] = accuracy;
  report["map"] = map_report;
  report["server_timing_ms"] = eval::timingToJson(times);
  report["server_wall_time_s"] = msSince(wall_start) / 1000.0;
  // CPU seconds of the process per stage (all threads): comparable on a shared machine, where
  // the wall times above include waiting for the cores.
  nlohmann::json cpu_j = nlohmann::json::object();
  for (const auto& [stage, seconds] : cpu.s) cpu_j[stage] = seconds;
  cpu_j["fuse_and_map"] = cpu.s["fuse"] + cpu.s["map"];
  cpu_j["total"] = processCpuS() - cpu_start;
  report["server_cpu_s"] = cpu_j;
  return out;
}

RunSummary runMultiRobot(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec_in,
                         const RunOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  PipelineSpec spec = spec_in;
  nlohmann::json sim_report;
  if (spec.simulate.enabled()) {
    const std::string dir = spec.simulate.cache_dir.empty()
                                ? (fs::path(options.out_dir) / "sim").string()
                                : spec.simulate.cache_dir;
    const auto start = std::chrono::steady_clock::now();
    renderSimulation(spec, dir);
    sim_report = {
        {"scene", spec.simulate.scene}, {"folder", dir}, {"seconds", msSince(start) / 1e3}};
    for (auto& r : spec.robots)
      if (r.grabber.type.empty()) {
        YAML::Node n;
        n["type"] = "tum";
        n["params"]["path"] = (fs::path(dir) / r.name).string();
        r.grabber = parseStageSpec(cfg, n, r.name + ".grabber");
      }
  }
  if (!spec.outputs.snapshots.empty()) {
    const std::string why = render::offscreenUnavailableReason();
    if (!why.empty())
      throw UnavailableError(why + "; or skip the snapshots with --set outputs.snapshots=[]");
  }

  fusion::InProcessTransport transport;
  std::vector<std::unique_ptr<RobotRunner>> robots;
  for (const auto& r : spec.robots)
    robots.push_back(std::make_unique<RobotRunner>(cfg, registry, spec, r.id, transport));

  // One thread per robot. The answers robots give each other depend only on the requester's
  // time (multi_robot.hpp), so the result does not depend on how the threads are scheduled.
  const auto robots_start = std::chrono::steady_clock::now();
  runEachOnThread(robots.size(), [&](std::size_t i) { robots[i]->run(options.progress); });
  const double robots_s = msSince(robots_start) / 1e3;

  std::map<int, Trajectory> gt;
  for (const auto& r : robots)
    if (!r->groundTruth().empty()) gt[r->id()] = r->groundTruth();
  FusionOutputs f = fuseAndWrite(cfg, registry, transport.takeUploads(), options, gt);

  RunSummary summary;
  summary.outputs = f.outputs;
  nlohmann::json& report = summary.report;
  report = f.report;
  const fusion::TrafficStats traffic = transport.traffic();
  for (const auto& r : robots) {
    nlohmann::json j = r->report();
    nlohmann::json bytes = nlohmann::json::object();
    if (auto it = traffic.by_robot.find(r->id()); it != traffic.by_robot.end())
      for (const auto& [kind, c] : it->second)
        bytes[kind] = {{"messages", c.messages}, {"bytes", c.bytes}};
    j["bytes_sent"] = bytes;
    std::size_t kf_bytes = 0;
    for (const auto& k : r->upload().keyframes) kf_bytes += k.bytes();
    j["keyframes_uploaded"] = r->upload().keyframes.size();
    j["bytes_per_keyframe"] =
        r->upload().keyframes.empty()
            ? 0.0
            : static_cast<double>(kf_bytes) / static_cast<double>(r->upload().keyframes.size());
    j["links_uploaded"] = r->upload().map.links.size();
    report["robots"].push_back(j);
  }
  report["bytes_total"] = traffic.totalBytes();
  if (!sim_report.is_null()) report["simulation"] = sim_report;
  report["robots_wall_time_s"] = robots_s;
  report["memory"] = eval::peakMemoryJson();
  report["wall_time_s"] = msSince(wall_start) / 1e3;
  const std::string report_path = (fs::path(options.out_dir) / "report.json").string();
  summary.outputs.push_back(report_path);
  report["outputs"] = summary.outputs;
  eval::writeJsonAtomically(report_path, report);
  return summary;
}

}  // namespace mapfuse
