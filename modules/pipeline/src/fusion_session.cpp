// The server side of a multi-robot pipeline: decode → fuse → refine → map → outputs
// (fusion_session.hpp).
#include "mapfuse/pipeline/fusion_session.hpp"

#include "mapfuse/pipeline/ate_plot.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <optional>
#include <set>

#include "map_scene.hpp"
#include "mapfuse/codec/keyframe_codec.hpp"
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
#include "mapfuse/pipeline/ate_plot.hpp"
#include "mapfuse/pipeline/output_writer.hpp"
#include "mapfuse/registration/refiner.hpp"
#include "mapfuse/render/snapshot.hpp"
#include "robot_bodies.hpp"
#include "threads.hpp"

namespace mapfuse {
namespace fs = std::filesystem;

namespace {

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

bool moved(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double max_m, double max_deg) {
  const Eigen::Isometry3d d = a.inverse() * b;
  return d.translation().norm() > max_m ||
         Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI > max_deg;
}

/// report.json `server_keyframes`: how the server held the keyframes (docs/scale.md, "Memory").
nlohmann::json keyframeStoreJson(const fusion::KeyframeStoreStats& st) {
  return {{"keyframes", st.keyframes},
          {"encoded_bytes", st.encoded_bytes},
          {"decodes", st.decodes},
          {"depth_decodes", st.depth_decodes},
          {"cache_hits", st.cache_hits},
          {"decoded_peak", st.decoded_peak},
          {"decoded_peak_bytes", st.decoded_peak_bytes},
          {"carved_keyframes", st.masked_keyframes},
          {"carved_pixels", st.masked_pixels}};
}

/// How far a mapped keyframe moved, in units of the re-integration thresholds (the larger of
/// translation and rotation): moved keyframes are re-integrated the farthest first.
double moveScore(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                 const LiveFusionParams& p) {
  const Eigen::Isometry3d d = a.inverse() * b;
  return std::max(
      d.translation().norm() / p.reintegrate_translation_m,
      Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI / p.reintegrate_rotation_deg);
}

}  // namespace

std::string LiveFusionParams::validate() const {
  if (!(period_s >= 0)) return "period_s must be >= 0";
  if (!(publish_period_s >= 0)) return "publish_period_s must be >= 0";
  if (!(map_publish_period_s >= 0)) return "map_publish_period_s must be >= 0";
  if (!(reintegrate_translation_m > 0 && reintegrate_rotation_deg > 0))
    return "reintegrate_translation_m and reintegrate_rotation_deg must be > 0";
  if (max_reintegrations_per_round < 0) return "max_reintegrations_per_round must be >= 0";
  if (folder.empty() || folder.find("..") != std::string::npos)
    return "folder must be a name inside the output folder";
  return "";
}

/// One robot's replicated log: its latest graph (its keyframes are in the session's store).
struct FusionSession::Log {
  fusion::RobotMap map;  ///< latest graph, links, frames; no keyframes (store_ holds them)
  std::uint64_t next_seq = 0;
  std::size_t keyframes = 0, bytes = 0;
  bool ended = false;
  std::int64_t last_made_ns = 0;
  std::vector<std::int64_t> keyframe_made_ns;  ///< by keyframe index
  double decode_cpu_ms = 0.0;                  ///< thread CPU spent decoding this robot's keyframes
  std::size_t decoded = 0;  ///< keyframes decoded once (decode()): the first `decoded` ones
};

FusionSession::FusionSession(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec)
    : cfg_(cfg),
      registry_(registry),
      spec_(spec),
      store_(std::make_unique<fusion::KeyframeStore>()) {
  if (!spec_.fusion.enabled())
    throw ConfigError(cfg.file() + ": the pipeline has no `fusion:` section");
  fuser_ = registry.of<fusion::Fuser>().create(cfg, spec_.fusion.fuser);
  fuser_->setOptimizer(registry.of<graph::Optimizer>().create(cfg, spec_.fusion.optimizer));
  if (!spec_.fusion.refiner.type.empty()) {
    fuser_->setRefiner(registry.of<Refiner>().create(cfg, spec_.fusion.refiner));
    // Live rounds without the dense refinement: the same fuser without a refiner.
    unrefined_ = registry.of<fusion::Fuser>().create(cfg, spec_.fusion.fuser);
    unrefined_->setOptimizer(registry.of<graph::Optimizer>().create(cfg, spec_.fusion.optimizer));
  }
  if (!spec_.outputs.map.type.empty())
    exporter_ = registry.of<Exporter>().create(cfg, spec_.outputs.map);
  for (const auto& r : spec_.robots) {
    auto l = std::make_unique<Log>();
    l->map.robot_id = r.id;
    l->map.name = r.name;
    logs_[r.id] = std::move(l);
  }
}

FusionSession::~FusionSession() = default;

FusionSession::Log& FusionSession::log(int robot) {
  auto it = logs_.find(robot);
  if (it == logs_.end())
    throw InputError("fusion: robot " + std::to_string(robot) + " is not one of the pipeline's");
  return *it->second;
}

std::string FusionSession::nameOf(int robot) const {
  auto it = logs_.find(robot);
  if (it != logs_.end() && !it->second->map.name.empty()) return it->second->map.name;
  return "robot" + std::to_string(robot);
}

bool FusionSession::add(const fusion::StreamEntry& e) {
  Log& l = log(e.robot);
  const std::string who = "robot " + std::to_string(e.robot) + ": entry " + std::to_string(e.seq);
  if (e.seq < l.next_seq) return false;  // resent
  if (e.seq > l.next_seq)
    throw InputError(who + " follows entry " + std::to_string(l.next_seq) + " (a gap)");
  if (l.ended) throw InputError(who + " comes after the robot's end");
  switch (e.kind) {
    case fusion::StreamEntry::Kind::kKeyframe:
      if (e.keyframe.robot_id != e.robot)
        throw InputError(who + " holds a keyframe of robot " + std::to_string(e.keyframe.robot_id));
      if (e.keyframe.index != static_cast<std::int64_t>(l.keyframes))
        throw InputError(who + ": keyframe " + std::to_string(e.keyframe.index) + " where " +
                         std::to_string(l.keyframes) + " was next");
      store_->add(e.keyframe);
      l.keyframe_made_ns.push_back(e.made_ns);
      ++l.keyframes;
      break;
    case fusion::StreamEntry::Kind::kGraph: {
      for (const PoseNode& n : e.delta.nodes)
        if (n.id.robot != e.robot)
          throw InputError(who + " holds node " + n.id.str() + " of another robot");
      try {
        fusion::applyDelta(l.map, e.delta);
      } catch (const InputError& err) {
        throw InputError(who + ": " + err.what());
      }
      if (!e.delta.empty()) graphs_changed_ = true;
      if (e.delta.changesLinks()) links_changed_ = true;
      break;
    }
    case fusion::StreamEntry::Kind::kEnd:
      l.ended = true;
      break;
  }
  l.bytes += e.bytes();
  l.last_made_ns = std::max(l.last_made_ns, e.made_ns);
  ++l.next_seq;
  return true;
}

void FusionSession::addUpload(fusion::RobotUpload upload) {
  Log& l = log(upload.map.robot_id);
  if (l.next_seq > 0)
    throw InputError("fusion: robot " + std::to_string(upload.map.robot_id) + " uploaded twice");
  std::uint64_t seq = 0;
  for (auto& k : upload.keyframes) {
    fusion::StreamEntry e;
    e.robot = upload.map.robot_id;
    e.seq = seq++;
    e.keyframe = std::move(k);
    add(e);
  }
  fusion::StreamEntry g;
  g.robot = upload.map.robot_id;
  g.seq = seq++;
  g.kind = fusion::StreamEntry::Kind::kGraph;
  upload.map.keyframes.clear();
  g.delta = fusion::diffMaps(fusion::RobotMap{}, upload.map);
  add(g);
  fusion::StreamEntry end;
  end.robot = g.robot;
  end.seq = seq;
  end.kind = fusion::StreamEntry::Kind::kEnd;
  add(end);
}

void FusionSession::setGroundTruth(std::map<int, Trajectory> ground_truth) {
  ground_truth_ = std::move(ground_truth);
}

void FusionSession::decode() {
  ScopedTimer t(times_["decode"]);
  CpuScope c(cpu_s_["decode"], cpu_clock_);
  // Each keyframe is decoded once here, so a bad one fails on arrival and its decode time is
  // measured; then only its encoded form stays (the stages decode what they need when they
  // need it, store_).
  std::vector<Log*> pending;
  for (auto& [id, l] : logs_)
    if (l->decoded < l->keyframes) pending.push_back(l.get());
  const auto decodeRobot = [&](std::size_t i) {
    Log& l = *pending[i];
    for (; l.decoded < l.keyframes; ++l.decoded)
      l.decode_cpu_ms += store_->check({l.map.robot_id, static_cast<std::int64_t>(l.decoded)});
  };
  // Decoding is per robot and independent: one thread per robot (in live rounds a few keyframes
  // at a time, on the calling thread, whose CPU is what is measured then).
  if (cpu_clock_ == CLOCK_THREAD_CPUTIME_ID)
    for (std::size_t i = 0; i < pending.size(); ++i) decodeRobot(i);
  else
    runEachOnThread(pending.size(), decodeRobot);
}

std::vector<FusionSession::Log*> FusionSession::robotsWithGraph() {
  std::vector<Log*> out;
  for (auto& [id, l] : logs_)
    if (!l->map.graph.empty()) out.push_back(l.get());
  return out;
}

bool FusionSession::fuse(bool refine) {
  const bool full = refine;  // the final fusion (or live rounds with live.refine)
  refine = refine && unrefined_ != nullptr;
  // A graph changed, or the last fusion was a live round and this one is the final one.
  if (!graphs_changed_ && !(full && !last_full_)) return false;
  std::vector<Log*> robots = robotsWithGraph();
  if (robots.empty()) return false;
  const auto start = std::chrono::steady_clock::now();
  CpuScope c(cpu_s_["fuse"], cpu_clock_);
  // The fuser reads the robots' maps in place (moved in and back) and the keyframes' images from
  // the store.
  // A link-node to a node not received yet (its robot's graph is on its way) waits for it.
  std::set<NodeId> nodes;
  for (Log* l : robots)
    for (const auto& [id, n] : l->map.graph.nodes()) nodes.insert(id);
  std::vector<fusion::RobotMap> maps;
  std::vector<std::vector<fusion::LinkNode>> waiting(robots.size());
  for (std::size_t i = 0; i < robots.size(); ++i) {
    fusion::RobotMap& m = robots[i]->map;
    std::vector<fusion::LinkNode> ready;
    for (auto& link : m.links)
      (nodes.count(link.observer) && nodes.count(link.observed) ? ready : waiting[i])
          .push_back(link);
    if (!waiting[i].empty()) {
      waiting[i].insert(waiting[i].begin(), ready.begin(), ready.end());  // the full list
      m.links = std::move(ready);
    }
    maps.push_back(std::move(m));
  }
  // Incremental: from the last fusion, the links decided again only when they changed (the set
  // of link-nodes whose nodes are all here, or the robots with a graph). The final fusion
  // (`refine`) decides them again always, as the batch fusion does.
  std::size_t ready_links = 0;
  for (const auto& m : maps) ready_links += m.links.size();
  const std::size_t with_graph = robots.size();
  // Live rounds start from the last solution; a refined fusion (the final one) from scratch, so
  // that a distributed run and the embedded one, whose live rounds fall elsewhere, end with the
  // same files.
  fusion::FusionPrior prior;
  if (fusions_ > 0 && warm_start_ && !full) prior.previous = &result_;
  prior.links_changed =
      links_changed_ || full || ready_links != fused_links_ || with_graph != fused_robots_;
  std::exception_ptr error;
  try {
    fusion::FusionResult r =
        (refine || !unrefined_ ? *fuser_ : *unrefined_).fuse(maps, prior, store_.get());
    result_ = std::move(r);
    last_full_ = full;
    regroupings_ += result_.regrouped ? 1 : 0;
    warm_fusions_ += result_.warm_started ? 1 : 0;
    fused_links_ = ready_links;
    fused_robots_ = with_graph;
    links_changed_ = false;
  } catch (...) {
    error = std::current_exception();
  }
  for (std::size_t i = 0; i < robots.size(); ++i) {
    robots[i]->map = std::move(maps[i]);
    if (!waiting[i].empty()) robots[i]->map.links = std::move(waiting[i]);
  }
  if (error) std::rethrow_exception(error);
  times_["fuse"].add(
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  graphs_changed_ = false;
  ++fusions_;
  return true;
}

void FusionSession::carve() {
  // Robots out of each other's keyframes at their fused poses, before any map is built. The
  // carve reads each keyframe's depth once; what it clears is kept as a mask the store applies
  // to every decode from now on.
  const std::map<int, Trajectory> trajectories = fusedTrajectories();
  std::vector<int> robots;
  for (const auto& [id, l] : logs_)
    if (l->next_seq > 0) robots.push_back(id);
  fusion::CarveMasks masks;
  carve_report_ = carveRobots(cfg_, spec_, *store_, robots, result_, trajectories, masks);
  for (const auto& [id, pixels] : masks) store_->addMask(id, pixels);
}

void FusionSession::map() {
  ScopedTimer t(times_["map"]);
  CpuScope c(cpu_s_["map"], cpu_clock_);
  const PoseGraph& g = result_.graph;
  const std::vector<int> main_group =
      result_.groups.empty() ? std::vector<int>{} : result_.groups[0].robots;
  const auto inMain = [&](int robot) {
    return std::find(main_group.begin(), main_group.end(), robot) != main_group.end();
  };
  // Each keyframe decoded when it is integrated and let go right after.
  const auto integrate = [&](Mapper& mapper, const fusion::RobotMap& m) {
    for (std::int64_t index : store_->withDepth(m.robot_id))
      if (g.hasNode({m.robot_id, index}))
        mapper.integrate(*store_->frame({m.robot_id, index}),
                         g.node({m.robot_id, index}).T_world_node);
  };
  std::vector<const fusion::RobotMap*> maps;
  for (const auto& [id, l] : logs_)
    if (l->next_seq > 0) maps.push_back(&l->map);
  // The final map replaces the live one (the outputs and inMap() read the final map from now on;
  // a later live round rebuilds it): its memory goes to the maps below.
  live_.reset();
  fused_ = registry_.of<Mapper>().create(cfg_, spec_.mapper);
  std::vector<std::unique_ptr<Mapper>> alone;
  for (std::size_t i = 0; i < maps.size(); ++i)
    alone.push_back(registry_.of<Mapper>().create(cfg_, spec_.mapper));
  std::vector<PointCloudRGB> clouds(maps.size());
  // A kind that merges (voxel) builds the fused map from the robots' own maps, so every keyframe
  // is integrated once; the others integrate the main group's keyframes again.
  const bool merge = !alone.empty() && fused_->canMerge(*alone.front());
  // The fused map and each robot's own map are independent: one thread each. Task maps.size() is
  // the fused map (when not merged).
  runEachOnThread(maps.size() + (merge ? 0 : 1), [&](std::size_t i) {
    if (i == maps.size()) {
      for (const auto* m : maps)
        if (inMain(m->robot_id)) integrate(*fused_, *m);
      fused_cloud_ = fused_->extractPointCloud();
    } else {
      integrate(*alone[i], *maps[i]);
      clouds[i] = alone[i]->extractPointCloud();
      if (!merge || !inMain(maps[i]->robot_id)) alone[i].reset();  // its cloud is all it gives
    }
  });
  if (merge) {
    // The first of the main group becomes the fused map and the others merge into it (the same
    // voxels as merging all into an empty map, without a copy of the first).
    bool first = true;
    for (std::size_t i = 0; i < maps.size(); ++i) {
      if (!inMain(maps[i]->robot_id)) continue;
      if (first) {
        fused_ = std::move(alone[i]);
      } else {
        fused_->merge(*alone[i]);
        alone[i].reset();  // merged: not kept beside the fused map
      }
      first = false;
    }
    fused_cloud_ = fused_->extractPointCloud();
  }
  merged_from_robot_maps_ = merge;
  ++map_revision_;
  robot_clouds_.clear();
  for (std::size_t i = 0; i < maps.size(); ++i)
    robot_clouds_[maps[i]->robot_id] = std::move(clouds[i]);
}

void FusionSession::updateLiveMap(const LiveFusionParams& p, int max_moves) {
  updateLiveMap(p, LiveMapStep::kAll, max_moves, {});
}

void FusionSession::addToLiveMap(const LiveFusionParams& p, const OnIntegrated& on_integrated) {
  updateLiveMap(p, LiveMapStep::kAddNew, 0, on_integrated);
}

FusionSession::LiveMapPlan FusionSession::planLiveMap(const LiveFusionParams& p,
                                                      const std::vector<int>& group) const {
  const PoseGraph& g = result_.graph;
  LiveMapPlan plan;
  std::vector<std::pair<double, NodeId>> moves;  // (how far, which), the farthest first
  for (int r : group)
    for (std::int64_t index : store_->withDepth(r)) {
      const NodeId id{r, index};
      if (!g.hasNode(id)) continue;
      auto it = live_integrated_.find(id);
      if (it == live_integrated_.end())
        plan.add.push_back(id);
      else if (moved(it->second, g.node(id).T_world_node, p.reintegrate_translation_m,
                     p.reintegrate_rotation_deg))
        moves.emplace_back(moveScore(it->second, g.node(id).T_world_node, p), id);
    }
  std::stable_sort(moves.begin(), moves.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  for (const auto& m : moves) plan.move.push_back(m.second);
  for (const auto& entry : live_integrated_)
    if (!std::binary_search(group.begin(), group.end(), entry.first.robot) ||
        !g.hasNode(entry.first))
      plan.remove.push_back(entry.first);
  return plan;
}

void FusionSession::updateLiveMap(const LiveFusionParams& p, LiveMapStep step, int max_moves,
                                  const OnIntegrated& on_integrated) {
  ScopedTimer t(times_["live_map"]);
  CpuScope c(cpu_s_["live_map"], cpu_clock_);
  const PoseGraph& g = result_.graph;
  std::vector<int> group = result_.groups.empty() ? std::vector<int>{} : result_.groups[0].robots;
  std::sort(group.begin(), group.end());
  // Keyframes are decoded from the store when integrated or taken out.
  const auto keyframe = [&](const NodeId& id) { return store_->frame(id); };
  // What the map holds against what it should: keyframes to add, to move, to take out.
  LiveMapPlan plan = planLiveMap(p, group);
  std::vector<NodeId>&add = plan.add, &move = plan.move, &remove = plan.remove;
  // A kind that can take a keyframe back out (voxel) re-integrates only the keyframes that
  // moved; the others (TSDF, OctoMap) are rebuilt from the stored keyframes at the new poses.
  const bool rebuild = !live_ || ((!move.empty() || !remove.empty()) && !live_->canDeintegrate());
  if (step == LiveMapStep::kAddNew && !rebuild) {  // the moves and removals come after
    move.clear();
    remove.clear();
  }
  // At most max_moves re-integrations now (a rebuild has none: it integrates everything anew).
  live_moves_pending_ = false;
  if (max_moves > 0 && !rebuild && move.size() > static_cast<std::size_t>(max_moves)) {
    move.resize(static_cast<std::size_t>(max_moves));
    live_moves_pending_ = true;
  }
  if (rebuild) {
    if (live_) ++rebuilds_;
    live_ = registry_.of<Mapper>().create(cfg_, spec_.mapper);
    live_integrated_.clear();
    add.clear();
    move.clear();
    remove.clear();
    for (int r : group)
      for (std::int64_t index : store_->withDepth(r))
        if (g.hasNode({r, index})) add.push_back({r, index});
  }
  for (const NodeId& id : remove) {
    live_->deintegrate(*keyframe(id), live_integrated_.at(id));
    live_integrated_.erase(id);
  }
  for (const NodeId& id : move) {
    const std::shared_ptr<const Frame> kf = keyframe(id);
    const Frame& frame = *kf;
    live_->deintegrate(frame, live_integrated_.at(id));
    const Eigen::Isometry3d& T = g.node(id).T_world_node;
    live_->integrate(frame, T);
    live_integrated_[id] = T;
  }
  for (const NodeId& id : add) {
    const Eigen::Isometry3d& T = g.node(id).T_world_node;
    live_->integrate(*keyframe(id), T);
    live_integrated_[id] = T;
    if (on_integrated) on_integrated(id);
  }
  if (rebuild || !add.empty() || !move.empty() || !remove.empty()) ++map_revision_;
  live_group_ = group;
  live_integrations_ += add.size() + move.size();
  live_reintegrations_ += move.size();
}

bool FusionSession::allEnded() const {
  for (const auto& [id, l] : logs_)
    if (!l->ended) return false;
  return !logs_.empty();
}

std::size_t FusionSession::edges() const {
  std::size_t n = 0;
  for (const auto& [id, l] : logs_) n += l->map.graph.edgeCount();
  return n;
}

nlohmann::json RobotLogStatus::toJson() const {
  nlohmann::json j = {{"id", robot},
                      {"name", name},
                      {"entries", entries},
                      {"keyframes", keyframes},
                      {"keyframes_in_map", keyframes_in_map},
                      {"keyframes_behind", keyframes_behind},
                      {"lag_s", lag_s},
                      {"nodes", nodes},
                      {"frames", frames},
                      {"links", links},
                      {"bytes", bytes},
                      {"ended", ended}};
  if (lost >= 0) j["lost"] = lost;  // a robot that never told (an older agent): no figure
  return j;
}

std::vector<RobotLogStatus> FusionSession::status(std::int64_t now_ns) const {
  std::vector<RobotLogStatus> out;
  for (const auto& [id, l] : logs_) {
    RobotLogStatus s;
    s.robot = id;
    s.name = nameOf(id);
    s.entries = l->next_seq;
    s.keyframes = l->keyframes;
    s.nodes = l->map.graph.nodeCount();
    s.frames = l->map.frames.size();
    s.links = l->map.links.size();
    s.bytes = l->bytes;
    s.lost = l->map.frames_lost;
    s.ended = l->ended;
    s.last_made_ns = l->last_made_ns;
    std::int64_t oldest = 0;
    for (std::size_t i = 0; i < l->keyframes; ++i) {
      // Undecoded keyframes are not in any map yet.
      const bool in = i < l->decoded && inMap({id, static_cast<std::int64_t>(i)});
      if (in) {
        ++s.keyframes_in_map;
      } else {
        ++s.keyframes_behind;
        if (oldest == 0 && i < l->keyframe_made_ns.size()) oldest = l->keyframe_made_ns[i];
      }
    }
    if (now_ns > 0 && oldest > 0 && now_ns > oldest)
      s.lag_s = 1e-9 * static_cast<double>(now_ns - oldest);
    out.push_back(s);
  }
  return out;
}

bool FusionSession::inMap(const NodeId& id) const {
  if (!fused_) return live_integrated_.count(id) > 0;
  // After map(): every keyframe of the largest group with depth and a fused pose.
  if (result_.groups.empty() || !result_.graph.hasNode(id)) return false;
  const auto& main = result_.groups[0].robots;
  if (std::find(main.begin(), main.end(), id.robot) == main.end()) return false;
  return store_->hasDepth(id);
}

std::map<int, Trajectory> FusionSession::fusedTrajectories() const {
  // Every frame follows its keyframe's fused pose.
  const PoseGraph& g = result_.graph;
  std::map<int, Trajectory> out;
  for (const auto& [id, l] : logs_) {
    if (l->next_seq == 0) continue;
    Trajectory& traj = out[id];
    for (const auto& f : l->map.frames)
      if (g.hasNode({id, f.keyframe}))
        traj.push_back(
            {f.timestamp_s, g.node({id, f.keyframe}).T_world_node * f.T_keyframe_camera});
  }
  return out;
}

std::map<int, Trajectory> FusionSession::groundTruth() const {
  // From the robots' frames, unless given.
  std::map<int, Trajectory> gt = ground_truth_;
  for (const auto& [id, l] : logs_)
    if (!gt.count(id)) {
      Trajectory t;
      for (const auto& f : l->map.frames)
        if (f.has_ground_truth) t.push_back({f.timestamp_s, f.T_world_camera_gt});
      if (!t.empty()) gt[id] = t;
    }
  return gt;
}

void FusionSession::writeMaps(OutputWriter& out, nlohmann::json& map_report) {
  map_report["merged_from_robot_maps"] = merged_from_robot_maps_;
  map_report["carve"] = carve_report_;
  // Loops below name their elements as variables, not structured bindings: the output lambdas
  // capture them, which C++17 allows only for variables (Clang refuses bindings).
  for (const auto& entry : robot_clouds_) {
    const int id = entry.first;
    const PointCloudRGB& cloud = entry.second;
    const std::string name = nameOf(id);
    if (exporter_)
      out.write("map_" + name, "map_" + name + ".ply",
                [&](const std::string& p) { exporter_->write(cloud, p); });
    map_report["points_" + name] = cloud.size();
  }
  if (exporter_)
    out.write("map", spec_.outputs.map_file,
              [&](const std::string& p) { exporter_->write(fused_cloud_, p); });
  for (const std::string& ext : fused_->nativeFormats()) {  // map.ot, map.bt, map_mesh.ply
    const bool mesh = ext == ".ply";
    out.write(mesh ? "mesh" : "octomap" + ext, mesh ? "map_mesh.ply" : "map" + ext,
              [&](const std::string& p) { fused_->exportNative(p); });
  }
  const MapStats st = fused_->stats();
  map_report["type"] = spec_.mapper.type;
  map_report["points"] = fused_cloud_.size();
  map_report["robots"] = result_.groups.empty() ? std::vector<int>{} : result_.groups[0].robots;
  map_report["cells"] = st.cells;
  map_report["frames_integrated"] = st.frames_integrated;
  map_report["memory_bytes"] = st.memory_bytes;
}

void FusionSession::writeTrajectoriesAndGraphs(OutputWriter& out,
                                               const std::map<int, Trajectory>& traj) {
  const PoseGraph& g = result_.graph;
  const std::map<int, Trajectory> ground_truth = groundTruth();
  for (const auto& entry : logs_) {
    const int id = entry.first;
    const auto& l = entry.second;
    if (l->next_seq == 0) continue;
    const fusion::RobotMap& m = l->map;
    const std::string name = nameOf(id);
    if (spec_.outputs.trajectories)
      out.write("trajectory_" + name, "trajectory_" + name + ".txt",
                [&](const std::string& p) { io::writeTumTrajectory(traj.at(id), p); });
    if (spec_.outputs.trajectories && ground_truth.count(id))
      out.write("groundtruth_" + name, "groundtruth_" + name + ".txt",
                [&](const std::string& p) { io::writeTumTrajectory(ground_truth.at(id), p); });
    Trajectory keyframes;
    for (std::size_t i = 0; i < l->decoded; ++i) {
      const NodeId n{id, static_cast<std::int64_t>(i)};
      if (g.hasNode(n))
        keyframes.push_back({store_->encoded(n).timestamp_s, g.node(n).T_world_node});
    }
    out.write("keyframes_" + name, "keyframes_" + name + ".txt",
              [&](const std::string& p) { io::writeTumTrajectory(keyframes, p); });
    out.write("graph_" + name, "graph_" + name + ".g2o",
              [&](const std::string& p) { io::writeG2o(m.graph, p); });
  }
  io::G2oWriteOptions gopt;
  gopt.ids = io::G2oIds::kAuto;
  out.write("graph_fused", "graph_fused.g2o",
            [&](const std::string& p) { io::writeG2o(g, p, gopt); });
}

nlohmann::json FusionSession::accuracyReport(const std::map<int, Trajectory>& traj,
                                             OutputWriter* plots) const {
  // Each group's robots aligned together, with one SE(3), to the ground truth.
  const std::map<int, Trajectory> ground_truth = groundTruth();
  nlohmann::json accuracy = nlohmann::json::object();
  for (std::size_t gi = 0; gi < result_.groups.size(); ++gi) {
    const auto& group = result_.groups[gi];
    Trajectory est_all, gt_all;
    bool all = true;
    for (std::size_t k = 0; k < group.robots.size(); ++k) {
      const int r = group.robots[k];
      if (!ground_truth.count(r) || !traj.count(r) || traj.at(r).size() < 3) {
        all = false;
        continue;
      }
      const double off = kRobotTimeOffset * static_cast<double>(k);
      for (auto p : traj.at(r)) est_all.push_back({p.timestamp_s + off, p.T_world_camera});
      for (auto p : ground_truth.at(r)) gt_all.push_back({p.timestamp_s + off, p.T_world_camera});
    }
    if (!all || est_all.size() < 3) continue;
    nlohmann::json ga;
    try {
      const eval::AteResult ate = eval::computeAte(gt_all, est_all);
      ga["ate_joint"] = ate;
      if (plots) {
        const std::string k = std::to_string(gi + 1);
        plots->write("ate_plot_group" + k, "ate_group" + k + ".png", [&](const std::string& p) {
          writeAtePlot(gt_all, est_all, {}, ate, "group " + k, p);
        });
      }
    } catch (const InputError& e) {
      ga["ate_joint"] = {{"error", e.what()}};
    }
    // The robots' frames are their first frames' cameras: the truth of T_reference_robot. The
    // ground-truth pose of a robot's own frame: its first frame with ground truth, moved back by
    // that frame's pose in the robot's own (unfused) graph.
    const auto first = [&](int robot) -> std::optional<Eigen::Isometry3d> {
      const fusion::RobotMap& m = logs_.at(robot)->map;
      for (const auto& f : m.frames)
        if (f.has_ground_truth)
          return f.T_world_camera_gt *
                 (m.graph.node({robot, f.keyframe}).T_world_node * f.T_keyframe_camera).inverse();
      return std::nullopt;
    };
    const int ref = group.robots.front();
    for (int r : group.robots) {
      if (r == ref || !ground_truth.count(ref)) continue;
      const auto a = first(ref), b = first(r);
      if (!a || !b || !group.T_reference_robot.count(r)) continue;
      const Eigen::Isometry3d truth = a->inverse() * *b;
      ga["T_reference_robot"][nameOf(r)] = {
          {"estimate", rowMajor(group.T_reference_robot.at(r))},
          {"truth", rowMajor(truth)},
          {"error", poseError(group.T_reference_robot.at(r), truth)}};
    }
    accuracy["group" + std::to_string(gi + 1)] = ga;
  }
  return accuracy;
}

nlohmann::json FusionSession::linksReport() const {
  // With ground truth (the simulator's), each link's error: its transform against the true
  // relative pose of the two keyframes, found by their timestamps.
  const std::map<int, Trajectory> ground_truth = groundTruth();
  const auto truthOf = [&](const NodeId& n) -> std::optional<Eigen::Isometry3d> {
    auto gt = ground_truth.find(n.robot);
    auto l = logs_.find(n.robot);
    if (gt == ground_truth.end() || l == logs_.end() || !l->second->map.graph.hasNode(n))
      return std::nullopt;
    const double t = l->second->map.graph.node(n).timestamp_s;
    const Trajectory& poses = gt->second;
    auto it = std::lower_bound(poses.begin(), poses.end(), t - 1e-6,
                               [](const StampedPose& p, double x) { return p.timestamp_s < x; });
    if (it == poses.end() || std::abs(it->timestamp_s - t) > 1e-6) return std::nullopt;
    return it->T_world_camera;
  };
  nlohmann::json links = nlohmann::json::array();
  for (const auto& d : result_.links) {
    nlohmann::json j{{"observer", d.link.observer.str()},
                     {"observed", d.link.observed.str()},
                     {"cue", d.link.cue},
                     {"t_s", d.link.timestamp_s},
                     {"inliers", d.link.inliers},
                     {"rmse_m", d.link.rmse_m},
                     {"accepted", d.accepted},
                     {"reason", d.reason}};
    const auto a = truthOf(d.link.observer), b = truthOf(d.link.observed);
    if (a && b) j["error_vs_truth"] = poseError(d.link.T_observer_observed, a->inverse() * *b);
    links.push_back(j);
  }
  return links;
}

nlohmann::json FusionSession::refinementReport() const {
  const fusion::RefinementStats& rs = result_.refinement;
  return {{"refiner", spec_.fusion.refiner.type},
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

nlohmann::json FusionSession::fusionReport() const {
  const fusion::FusionResult& fr = result_;
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& gr : fr.groups) {
    nlohmann::json j{{"robots", gr.robots}};
    for (const auto& [r, T] : gr.T_reference_robot) j["T_reference_robot"][nameOf(r)] = rowMajor(T);
    groups.push_back(j);
  }
  std::size_t accepted = 0;
  for (const auto& d : fr.links) accepted += d.accepted ? 1 : 0;
  nlohmann::json j = {{"fuser", spec_.fusion.fuser.type},
                      {"optimizer", spec_.fusion.optimizer.type},
                      {"merged", fr.groups.size() == 1},
                      {"groups", groups},
                      {"order", fr.order},
                      {"links_proposed", fr.links.size()},
                      {"links_accepted", accepted},
                      {"links_rejected", fr.links.size() - accepted},
                      {"links", linksReport()},
                      {"optimization",
                       {{"initial_chi2", fr.optimizer.initial.chi2},
                        {"final_chi2", fr.optimizer.final_cost.chi2},
                        {"iterations", fr.optimizer.iterations},
                        {"usable", fr.optimizer.usable},
                        {"reason", fr.optimizer.reason},
                        {"total_ms", fr.optimizer.total_ms}}},
                      {"timing_ms", eval::timingToJson(fr.times)}};
  if (!spec_.fusion.refiner.type.empty()) j["refinement"] = refinementReport();
  if (fr.groups.size() > 1) {
    std::string msg = "robots were not all merged: groups";
    for (const auto& gr : fr.groups) {
      msg += " [";
      for (std::size_t i = 0; i < gr.robots.size(); ++i)
        msg += (i ? " " : "") + nameOf(gr.robots[i]);
      msg += "]";
    }
    j["unmerged"] = msg;
  }
  return j;
}

FusionOutputs FusionSession::writeOutputs(OutputWriter& out) {
  if (!fused_) throw InputError("fusion: writeOutputs() before map()");
  FusionOutputs o;
  o.fusion = result_;
  o.trajectories = fusedTrajectories();
  for (const auto& [id, l] : logs_)
    if (l->decoded > 0)
      o.decode_cpu_ms_per_keyframe[id] = l->decode_cpu_ms / static_cast<double>(l->decoded);
  nlohmann::json map_report = nlohmann::json::object();
  writeMaps(out, map_report);
  writeTrajectoriesAndGraphs(out, o.trajectories);
  const nlohmann::json accuracy = accuracyReport(o.trajectories, &out);

  std::vector<render::TrajectoryOverlay> overlays;
  if (!result_.groups.empty())
    for (const auto& [id, l] : logs_) {
      const auto& main = result_.groups[0].robots;
      if (std::find(main.begin(), main.end(), id) == main.end()) continue;
      render::TrajectoryOverlay ov;
      ov.poses = o.trajectories[id];
      ov.color = render::trajectoryColor(static_cast<int>(overlays.size()), false);
      ov.label = nameOf(id);
      overlays.push_back(std::move(ov));
    }
  for (const auto& view : spec_.outputs.snapshots) {
    render::SnapshotOptions so;
    so.view = render::parseView(view);
    so.width_px = spec_.outputs.snapshot_width;
    so.height_px = spec_.outputs.snapshot_height;
    ScopedTimer t(times_["snapshots"]);
    CpuScope c(cpu_s_["snapshots"], cpu_clock_);
    out.write("snapshot_" + view, view + ".png", [&](const std::string& p) {
      render::renderSnapshot(snapshotSceneOf(*fused_, fused_cloud_), overlays, so, p);
    });
  }

  nlohmann::json& report = o.report;
  report["pipeline"] = spec_.name;
  report["config_file"] = cfg_.file();
  report["poses"] = "slam";
  report["fusion"] = fusionReport();
  if (report["fusion"].contains("unmerged"))
    logger().warn("{}", report["fusion"]["unmerged"].get<std::string>());
  report["accuracy"] = accuracy;
  report["map"] = map_report;
  report["server_timing_ms"] = eval::timingToJson(times_);
  report["server_keyframes"] = keyframeStoreJson(store_->stats());
  o.outputs = out.files();
  o.failures = out.failures();
  return o;
}

PointCloudRGB FusionSession::liveMapCloud() {
  CpuScope c(cpu_s_["publish_extract_map"], cpu_clock_);
  return live_ ? live_->extractPointCloud() : PointCloudRGB{};
}

std::unique_ptr<Mapper> FusionSession::liveMapSnapshot() {
  CpuScope c(cpu_s_["publish_snapshot_map"], cpu_clock_);
  return fused_ || !live_ ? nullptr : live_->snapshot();
}

PointCloudRGB FusionSession::currentMapCloud() {
  if (fused_) return fused_cloud_;
  return liveMapCloud();
}

bool FusionSession::writeLiveOutputs(OutputWriter& out, std::uint64_t version,
                                     const nlohmann::json& extra, std::int64_t now_ns,
                                     const std::string& reuse_map_from, std::uint64_t map_version) {
  LiveOutputs o = liveOutputs(version, extra, now_ns);
  const bool reuse = !reuse_map_from.empty();
  PointCloudRGB cloud;
  if (o.has_map && !reuse) cloud = currentMapCloud();
  return writeLiveOutputs(out, o, reuse ? nullptr : &cloud, reuse_map_from, map_version);
}

FusionSession::LiveOutputs FusionSession::liveOutputs(std::uint64_t version,
                                                      const nlohmann::json& extra,
                                                      std::int64_t now_ns) const {
  LiveOutputs o;
  o.version = version;
  const std::map<int, Trajectory> traj = fusedTrajectories();
  for (const auto& entry : traj) o.trajectories[nameOf(entry.first)] = entry.second;
  o.graph = result_.graph;
  o.has_map = (fused_ || live_) && exporter_;
  nlohmann::json& report = o.report;
  report["version"] = version;
  report["mode"] = "live";
  report["pipeline"] = spec_.name;
  report["final"] = allEnded();
  nlohmann::json robots = nlohmann::json::array();
  const std::vector<RobotLogStatus> st = status(now_ns);
  for (const RobotLogStatus& s : st) robots.push_back(s.toJson());
  report["robots"] = robots;
  report["fusion"] = fusionReport();
  report["fusions"] = fusions_;
  report["regroupings"] = regroupings_;
  report["warm_fusions"] = warm_fusions_;
  for (auto it = extra.begin(); it != extra.end(); ++it) report[it.key()] = it.value();
  std::size_t in_map = 0;
  for (const RobotLogStatus& s : st) in_map += s.keyframes_in_map;
  report["map"] = {
      {"type", spec_.mapper.type},
      {"keyframes", in_map},
      {"rebuilds", rebuilds_},
      {"integrations", live_integrations_},
      {"reintegrations", live_reintegrations_},
      {"robots", fused_ ? (result_.groups.empty() ? std::vector<int>{} : result_.groups[0].robots)
                        : live_group_}};
  if (!result_.groups.empty()) report["accuracy"] = accuracyReport(traj);
  return o;
}

bool FusionSession::writeLiveOutputs(OutputWriter& out, LiveOutputs& o, const PointCloudRGB* cloud,
                                     const std::string& reuse_map_from,
                                     std::uint64_t map_version) const {
  bool has_map = false;
  const bool reuse = cloud == nullptr;
  if (o.has_map && reuse && !reuse_map_from.empty()) {
    const fs::path from = fs::path(reuse_map_from) / spec_.outputs.map_file;
    has_map = out.write("map", spec_.outputs.map_file, [&](const std::string& p) {
      std::error_code ec;
      fs::create_hard_link(from, p, ec);
      if (ec) fs::copy_file(from, p);  // throws naming both files
    });
  } else if (o.has_map && !reuse) {
    has_map = out.write("map", spec_.outputs.map_file,
                        [&](const std::string& p) { exporter_->write(*cloud, p); });
  }
  for (const auto& entry : o.trajectories) {
    const Trajectory& t = entry.second;
    out.write("trajectory_" + entry.first, "trajectory_" + entry.first + ".txt",
              [&](const std::string& p) { io::writeTumTrajectory(t, p); });
  }
  io::G2oWriteOptions gopt;
  gopt.ids = io::G2oIds::kAuto;
  out.write("graph_fused", "graph_fused.g2o",
            [&](const std::string& p) { io::writeG2o(o.graph, p, gopt); });
  nlohmann::json& map = o.report["map"];
  map["file_version"] = has_map ? (reuse ? map_version : o.version) : 0;
  map["file_reused"] = has_map && reuse;
  out.writeReport(o.report);
  return has_map;
}

FusionOutputs finishFusion(FusionSession& session, OutputWriter& out) {
  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start_ms = processCpuMs();
  session.setCpuClock(CLOCK_PROCESS_CPUTIME_ID);
  session.decode();
  session.fuse();
  session.carve();
  session.map();
  FusionOutputs o = session.writeOutputs(out);
  o.report["server_wall_time_s"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  // CPU seconds of the process per stage (all threads): comparable on a shared machine, where
  // the wall times above include waiting for the cores.
  nlohmann::json cpu_j = nlohmann::json::object();
  std::map<std::string, double> cpu = session.cpuSeconds();
  for (const auto& [stage, seconds] : cpu) cpu_j[stage] = seconds;
  cpu_j["fuse_and_map"] = cpu["fuse"] + cpu["map"];
  cpu_j["total"] = (processCpuMs() - cpu_start_ms) / 1e3;
  o.report["server_cpu_s"] = cpu_j;
  return o;
}

FusionOutputs fuseAndWrite(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
                           std::vector<fusion::RobotUpload> uploads, OutputWriter& out,
                           const std::map<int, Trajectory>& ground_truth) {
  FusionSession session(cfg, registry, spec);
  if (uploads.empty()) throw InputError("fusion: no robot uploaded anything");
  for (auto& u : uploads) session.addUpload(std::move(u));
  session.setGroundTruth(ground_truth);
  return finishFusion(session, out);
}

FusionOutputs fuseAndWrite(const Config& cfg, PluginRegistry& registry,
                           std::vector<fusion::RobotUpload> uploads, const RunOptions& options,
                           const std::map<int, Trajectory>& ground_truth) {
  const PipelineSpec spec = parsePipeline(cfg, registry);
  OutputWriter out(options.out_dir);
  return fuseAndWrite(cfg, registry, spec, std::move(uploads), out, ground_truth);
}

}  // namespace mapfuse
