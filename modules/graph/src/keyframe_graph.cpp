// Graph builder `keyframe_graph` (see keyframe_graph.hpp).
#include "mapfuse/graph/keyframe_graph.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/timing.hpp"

namespace mapfuse::graph {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

/// Coarse, countable reason of a registration status (report.json keys).
std::string reasonOf(RegistrationStatus s) {
  switch (s) {
    case RegistrationStatus::kOk:
      return "ok";
    case RegistrationStatus::kInvalidInput:
      return "no colour";
    case RegistrationStatus::kNoDepth:
      return "no depth";
    case RegistrationStatus::kTooFewFeatures:
      return "too few features";
    case RegistrationStatus::kTooFewMatches:
      return "too few matches";
    case RegistrationStatus::kRansacFailed:
      return "ransac failed";
    case RegistrationStatus::kTooFewPoints:
      return "refiner: too few points";
    case RegistrationStatus::kNotConverged:
      return "refiner: not converged";
  }
  return "unknown";
}

/// The refiner's information, or a weak isotropic one when it gave none usable.
Matrix6d usableInformation(const Matrix6d& information) {
  const Matrix6d sym = 0.5 * (information + information.transpose());
  if (sym.allFinite() && sym.determinant() > 0.0 && sym.llt().info() == Eigen::Success) return sym;
  return Matrix6d::Identity();
}

}  // namespace

std::string KeyframeGraphParams::validate() const {
  for (const auto& [name, gate] : {std::pair{"track_gate", &track_gate},
                                   {"loop_gate", &loop_gate},
                                   {"dense_gate", &dense_gate}})
    if (const std::string why = gate->validate(); !why.empty())
      return std::string(name) + "." + why;
  if (track_gate.min_inliers < 3) return "track_gate.min_inliers must be >= 3";
  if (!(keyframe_translation_m > 0) || !(keyframe_rotation_deg > 0))
    return "keyframe_translation_m and keyframe_rotation_deg must be > 0";
  if (!(keyframe_min_overlap >= 0 && keyframe_min_overlap <= 1))
    return "keyframe_min_overlap must be in 0..1";
  if (keyframe_min_overlap < track_gate.min_fitness && keyframe_min_overlap > 0)
    return "keyframe_min_overlap must be >= track_gate.min_fitness (a keyframe is made before "
           "tracking "
           "fails)";
  if (!(keyframe_min_inlier_ratio >= 0 && keyframe_min_inlier_ratio <= 1))
    return "keyframe_min_inlier_ratio must be in 0..1";
  if (!(loop.radius_m >= 0)) return "loop_radius_m must be >= 0";
  if (!(loop.max_angle_deg >= 0 && loop.max_angle_deg <= 180))
    return "loop_max_angle_deg must be in 0..180";
  if (loop.max_candidates < 0) return "loop_candidates must be >= 0";
  if (loop.skip_recent < 1)
    return "loop_skip_recent must be >= 1 (the previous keyframe is odometry)";
  if (loop.appearance_candidates < 0) return "loop_appearance_candidates must be >= 0";
  if (!(loop.min_similarity >= 0 && loop.min_similarity <= 1) ||
      !(loop.min_appearance_similarity >= 0 && loop.min_appearance_similarity <= 1))
    return "loop similarities must be in 0..1";
  if (loop_gate.min_inliers < 3) return "loop_gate.min_inliers must be >= 3";
  if (!(loop_geometric_min_fitness >= 0 && loop_geometric_min_fitness <= 1))
    return "loop_geometric_min_fitness must be in 0..1";
  if (!(motion_max_disagreement_m > 0) || !(motion_max_disagreement_deg > 0))
    return "motion_max_disagreement_m and motion_max_disagreement_deg must be > 0";
  if (!(loop_max_residual_m > 0) || !(loop_max_residual_deg > 0))
    return "loop_max_residual_m and loop_max_residual_deg must be > 0";
  if (!(dense_radius_m >= 0)) return "dense_radius_m must be >= 0";
  if (!(dense_max_angle_deg >= 0 && dense_max_angle_deg <= 180))
    return "dense_max_angle_deg must be in 0..180";
  if (final_pass_candidates < 0) return "final_pass_candidates must be >= 0";
  if (bow_words < 1) return "bow_words must be >= 1";
  if (bow_iterations < 0) return "bow_iterations must be >= 0";
  if (optimize_every < 0) return "optimize_every must be >= 0";
  if (relocalise_recent < 0 || relocalise_candidates < 0)
    return "relocalise_recent and relocalise_candidates must be >= 0";
  if (new_segment_after_lost < 0) return "new_segment_after_lost must be >= 0";
  if (!(new_segment_information >= 0)) return "new_segment_information must be >= 0";
  if (refiner_frames_kept < 0) return "refiner_frames_kept must be >= 0 (0 = all)";
  return "";
}

struct KeyframeGraphBuilder::Cached {
  FeatureSet features;
  RefinerFrame refiner;            ///< empty while dropped (refinerFrame() prepares it again)
  bool refiner_dropped = false;    ///< only for keyframes released with a reload
  std::size_t refiner_points = 0;  ///< of the first preparation: a reload must give as many
};

struct KeyframeGraphBuilder::Candidate {
  Frame frame;
  Cached cached;
  std::int64_t keyframe = 0;
  Eigen::Isometry3d T_keyframe_camera = Eigen::Isometry3d::Identity();
  Matrix6d information = Matrix6d::Identity();
  std::size_t trajectory_index = 0;
};

struct KeyframeGraphBuilder::Odometry {
  bool ok = false;
  std::string reason;  ///< countable, when not ok
  std::string detail;  ///< for logs
  Eigen::Isometry3d T_keyframe_camera = Eigen::Isometry3d::Identity();
  Matrix6d information = Matrix6d::Identity();
  double fitness = 0.0;
  double inlier_ratio = 0.0;    ///< keypoint inliers / matches (0 without keypoints)
  bool from_keypoints = false;  ///< the accepted estimate started from the keypoints' one
  std::size_t keypoint_inliers = 0;
};

KeyframeGraphBuilder::KeyframeGraphBuilder(Params params)
    : p_(std::move(params)),
      appearance_(p_.bow_words, p_.bow_iterations, static_cast<unsigned>(p_.seed)) {
  if (const std::string bad = p_.validate(); !bad.empty())
    throw ConfigError("graph_builder 'keyframe_graph': " + bad);
}

KeyframeGraphBuilder::~KeyframeGraphBuilder() = default;

void KeyframeGraphBuilder::doSetStages(std::unique_ptr<KeypointRegistration> keypoints,
                                       std::unique_ptr<Refiner> refiner,
                                       std::unique_ptr<Optimizer> optimizer) {
  keypoints_ = std::move(keypoints);
  refiner_ = std::move(refiner);
  optimizer_ = std::move(optimizer);
}

Eigen::Isometry3d KeyframeGraphBuilder::worldPose(std::int64_t keyframe) const {
  return graph_.node(node(keyframe)).T_world_node;
}

const FeatureSet* KeyframeGraphBuilder::doKeyframeFeatures(std::int64_t index) const {
  if (index < 0 || static_cast<std::size_t>(index) >= cache_.size()) return nullptr;
  return &cache_[static_cast<std::size_t>(index)]->features;
}

RefinerFrame KeyframeGraphBuilder::doKeyframeRefinerFrame(std::int64_t index) {
  if (index < 0 || static_cast<std::size_t>(index) >= cache_.size()) return {};
  return refinerFrame(index);
}

std::size_t KeyframeGraphBuilder::doReleaseImages(std::int64_t index, DepthReload reload) {
  // Every registration against a keyframe reads cache_ (features, refiner frame), never its
  // images: they are only the caller's. With a reload the refiner frame may go too.
  if (index < 0 || static_cast<std::size_t>(index) >= keyframes_.size() ||
      !cache_[static_cast<std::size_t>(index)])
    return 0;
  Frame& f = keyframes_[static_cast<std::size_t>(index)].frame;
  const std::size_t bytes = (f.color.empty() ? 0 : f.color.pixelCount() * ColorImage::kChannels) +
                            (f.depth.empty() ? 0 : f.depth.pixelCount() * sizeof(float));
  f.color = ColorImage();
  f.depth = DepthImage();
  if (reload && p_.refiner_frames_kept > 0 && !reload_[static_cast<std::size_t>(index)]) {
    reload_[static_cast<std::size_t>(index)] = std::move(reload);
    touchRefinerFrame(index);
  }
  return bytes;
}

void KeyframeGraphBuilder::touchRefinerFrame(std::int64_t keyframe) {
  if (!reload_[static_cast<std::size_t>(keyframe)]) return;  // kept for good
  auto& kept = kept_refiner_frames_;
  kept.erase(std::remove(kept.begin(), kept.end(), keyframe), kept.end());
  kept.push_front(keyframe);
  while (kept.size() > static_cast<std::size_t>(p_.refiner_frames_kept)) {
    Cached& c = *cache_[static_cast<std::size_t>(kept.back())];
    c.refiner = RefinerFrame();  // a registration in progress holds its own copy
    c.refiner_dropped = true;
    ++stats_.refiner_frames_dropped;
    kept.pop_back();
  }
}

RefinerFrame KeyframeGraphBuilder::refinerFrame(std::int64_t keyframe) {
  Cached& c = *cache_.at(static_cast<std::size_t>(keyframe));
  if (c.refiner_dropped) {
    ScopedTimer timer(stats_.times["refiner_reload"]);
    Frame f = keyframes_[static_cast<std::size_t>(keyframe)].frame;  // without images
    f.depth = reload_[static_cast<std::size_t>(keyframe)]();
    RefinerFrame again = refiner_->prepare(f);
    if (again.status() != RegistrationStatus::kOk || again.pointCount() != c.refiner_points)
      throw InputError("keyframe_graph: keyframe " + std::to_string(keyframe) +
                       "'s reloaded depth is not the one it was given (" +
                       std::to_string(again.pointCount()) + " refiner points, " +
                       std::to_string(c.refiner_points) + " at first)");
    c.refiner = std::move(again);
    c.refiner_dropped = false;
    ++stats_.refiner_frames_reloaded;
  }
  touchRefinerFrame(keyframe);
  return c.refiner;
}

KeyframeGraphBuilder::Source KeyframeGraphBuilder::sourceOf(const Cached& frame) const {
  return {frame.features, [&frame] { return frame.refiner; }};
}

KeyframeGraphBuilder::Source KeyframeGraphBuilder::sourceOf(std::int64_t keyframe) {
  return {cache_.at(static_cast<std::size_t>(keyframe))->features,
          [this, keyframe] { return refinerFrame(keyframe); }};
}

// --- registration of a frame against one keyframe --------------------------------------------

/// One frame's registration against one keyframe (registerAgainst()): the keypoint estimate,
/// refinements from it and from the motion model, and which of them is taken.
struct KeyframeGraphBuilder::Registration {
  Registration(KeyframeGraphBuilder& b, std::int64_t k, const Source& s, bool loop, PhaseTimes& t)
      : builder(b),
        keyframe(k),
        source(s),
        is_loop(loop),
        times(t),
        gate(loop ? b.p_.loop_gate : b.p_.track_gate),
        geometric(gate) {
    geometric.min_fitness = b.p_.loop_geometric_min_fitness;
  }

  KeyframeGraphBuilder& builder;
  std::int64_t keyframe;
  const Source& source;
  bool is_loop;
  PhaseTimes& times;
  const RegistrationGate& gate;
  RegistrationGate geometric;  ///< a loop without keypoints rests on geometry: it must overlap more
  RegistrationResult kp;
  /// Read only when a refinement is tried (prepared again if dropped).
  std::optional<RefinerFrame> target_refiner, source_refiner;
  /// The keypoints' refined estimate when only its overlap was too low (keypoints and geometry
  /// agree on it); see keepsAgreed().
  std::optional<Odometry> agreed;
  Odometry out;

  void accept(Odometry& o, const RegistrationResult& r, bool from_keypoints) const {
    o.ok = true;
    o.reason.clear();
    o.T_keyframe_camera = r.T_target_source;
    o.information = usableInformation(r.information);
    o.fitness = r.fitness;
    o.inlier_ratio = from_keypoints ? kp.fitness : 0.0;
    o.from_keypoints = from_keypoints;
  }

  /// From keypoints: their inliers go along, for a refiner that weighs features as well; a
  /// motion-model guess goes alone.
  RegistrationResult refine(const Eigen::Isometry3d& guess, bool from_keypoints) {
    if (!target_refiner) target_refiner = builder.refinerFrame(keyframe);
    if (!source_refiner) source_refiner = source.refiner();
    const Refiner& refiner = *builder.refiner_;
    RegistrationResult r =
        from_keypoints ? refiner.refine(*target_refiner, *source_refiner, guess, kp.features)
                       : refiner.refine(*target_refiner, *source_refiner, guess);
    times.refine_ms += r.time.refine_ms + r.time.information_ms;
    return r;
  }

  /// A geometry-only estimate that contradicts keypoints the geometry agreed with is not a
  /// fallback but a different answer: against a far wall or a strip of floor GICP slides to a
  /// local optimum that can overlap better than the true pose (office, robot1 frames 856-859:
  /// 200-250 keypoint inliers agreed with their refinement to 2 mm at overlap 0.29-0.32; the
  /// motion model's refinement, 7 cm and 1.5 deg away, was taken). The agreed estimate is taken
  /// instead. When the keypoints' own refinement moved far from them, the keypoints are the
  /// suspect and the motion model answers as before.
  bool keepsAgreed(const RegistrationResult& r) {
    const Params& p = builder.p_;
    const Eigen::Isometry3d d = agreed->T_keyframe_camera.inverse() * r.T_target_source;
    if (!(d.translation().norm() > p.motion_max_disagreement_m ||
          rotationAngle(d) * kDegPerRad > p.motion_max_disagreement_deg))
      return false;
    logger().trace(
        "keyframe_graph: motion-model estimate against keyframe {} is {} from the "
        "keypoints' (fitness {:.3f}); keeping the keypoints'",
        keyframe, describePose(d), agreed->fitness);
    out = *agreed;
    return true;
  }

  /// Why a refinement was not taken, unless an estimate was taken already.
  void reject(const RegistrationResult& r, const GateCheck& check, const Eigen::Isometry3d& guess,
              bool from_keypoints) {
    logger().trace(
        "keyframe_graph: {} refinement against keyframe {} rejected ({}): {}, fitness "
        "{:.3f}, correction {:.3f} m {:.2f} deg",
        from_keypoints ? "keypoint" : "motion-model", keyframe, static_cast<int>(check.verdict),
        r.message, r.fitness, check.correction_m, check.correction_deg);
    if (out.ok) return;
    if (check.verdict == GateVerdict::kRefinerFailed) {
      out.reason = reasonOf(r.status), out.detail = r.message;
    } else if (check.verdict == GateVerdict::kLowOverlap) {
      out.reason = "refiner: low overlap";
      out.detail = "fitness " + std::to_string(r.fitness) + ", rmse " +
                   std::to_string(r.inlier_rmse_m) + " m";
    } else {
      out.reason = "refiner: disagrees with keypoints";
      out.detail = describePose(guess.inverse() * r.T_target_source);
    }
  }

  /// Refines from `guess`; the refined transform must agree with keypoints it started from, a
  /// motion-model guess need not.
  void attempt(const Eigen::Isometry3d& guess, bool from_keypoints) {
    const RegistrationResult r = refine(guess, from_keypoints);
    const GateCheck check = from_keypoints ? verifyRefinement(guess, r, gate)
                                           : checkOverlap(r, is_loop ? geometric : gate);
    if (from_keypoints && check.verdict == GateVerdict::kLowOverlap &&
        check.correction_m <= gate.max_correction_m &&
        check.correction_deg <= gate.max_correction_deg && r.ok()) {
      agreed.emplace();
      agreed->keypoint_inliers = out.keypoint_inliers;  // for the per-frame log line
      accept(*agreed, r, true);
    }
    if (!is_loop && !from_keypoints && agreed && check.accepted() && !out.ok && keepsAgreed(r))
      return;
    if (!check.accepted()) return reject(r, check, guess, from_keypoints);
    accept(out, r, from_keypoints);
  }
};

KeyframeGraphBuilder::Odometry KeyframeGraphBuilder::registerAgainst(
    std::int64_t keyframe, const Source& source, const std::optional<Eigen::Isometry3d>& motion,
    bool is_loop, PhaseTimes& times) {
  const Cached& target = *cache_.at(static_cast<std::size_t>(keyframe));
  Registration g(*this, keyframe, source, is_loop, times);
  g.kp = keypoints_->match(target.features, source.features);
  const RegistrationResult& kp = g.kp;
  times.matching_ms += kp.time.matching_ms;
  times.ransac_ms += kp.time.ransac_ms;
  const bool kp_ok = checkKeypoints(kp, g.gate).accepted();
  g.out.keypoint_inliers = kp.ok() ? kp.inliers : 0;
  g.out.reason = kp.ok() ? "too few inliers" : reasonOf(kp.status);
  g.out.detail = kp.ok() ? std::to_string(kp.inliers) + " RANSAC inliers" : kp.message;

  if (kp_ok) g.attempt(kp.T_target_source, true);
  // The motion model covers texture-less frames and keypoint estimates the refiner rejects. It
  // never overrides an accepted keypoint estimate: after a jump the refiner can converge from a
  // wrong guess to a local optimum that overlaps as well.
  if (!is_loop && p_.motion_model && motion && !g.out.ok) g.attempt(*motion, false);
  // Loops: the current estimate of the relative pose, for near candidates whose keypoints failed.
  if (is_loop && p_.loop_geometric_min_fitness > 0 && motion && !g.out.ok)
    g.attempt(*motion, false);
  return g.out;
}

// --- graph bookkeeping -----------------------------------------------------------------------

std::int64_t KeyframeGraphBuilder::addKeyframe(const Frame& frame, Cached cached,
                                               const Eigen::Isometry3d& T_world,
                                               std::optional<std::int64_t> from,
                                               const Eigen::Isometry3d& T_from_to,
                                               const Matrix6d& information, EdgeKind kind) {
  const auto index = static_cast<std::int64_t>(keyframes_.size());
  PoseNode n;
  n.id = node(index);
  n.T_world_node = orthonormalized(T_world);
  n.timestamp_s = frame.timestamp_s;
  n.fixed = index == 0;  // gauge
  graph_.addNode(n);
  if (from) {
    PoseEdge e;
    e.from = node(*from);
    e.to = n.id;
    e.T_from_to = orthonormalized(T_from_to);
    e.information = information;
    e.kind = kind;
    graph_.addEdge(e);
  }
  Keyframe kf;
  kf.robot_id = robotId();
  kf.index = index;
  kf.frame = frame;
  kf.frame.robot_id = robotId();
  keyframes_.push_back(std::move(kf));
  appearance_.add(index, cached.features);
  cached.refiner_points = cached.refiner.pointCount();
  cache_.push_back(std::make_unique<Cached>(std::move(cached)));
  reload_.emplace_back();
  reference_ = index;
  ++stats_.keyframes;
  ++keyframes_since_optimize_;
  return index;
}

void KeyframeGraphBuilder::searchLoops(std::int64_t keyframe, int max_candidates) {
  if (max_candidates <= 0) return;
  ScopedTimer timer(stats_.times["loop_closure"]);
  LoopSearchParams lp = p_.loop;
  lp.max_candidates = max_candidates;
  std::map<std::int64_t, Eigen::Isometry3d> poses;
  for (const auto& [id, n] : graph_.nodes())
    if (id.robot == robotId()) poses[id.index] = n.T_world_node;
  std::vector<std::int64_t> exclude;
  for (const auto& e : graph_.edges()) {  // already connected
    if (e.to == node(keyframe)) exclude.push_back(e.from.index);
    if (e.from == node(keyframe)) exclude.push_back(e.to.index);
  }
  for (const auto& [a, b] : tried_pairs_)
    if (b == keyframe) exclude.push_back(a);
  const BowHistogram* h = appearance_.find(keyframe);
  const std::vector<LoopCandidate> candidates = findLoopCandidates(
      keyframe, worldPose(keyframe), poses, appearance_, h ? *h : BowHistogram{}, lp, exclude);
  PhaseTimes ignored;
  for (const LoopCandidate& c : candidates) {
    tried_pairs_.emplace(c.keyframe, keyframe);
    ++stats_.loop_closures_proposed;
    std::optional<Eigen::Isometry3d> estimate;
    if (c.near) estimate = worldPose(c.keyframe).inverse() * worldPose(keyframe);
    const Odometry o = registerAgainst(c.keyframe, sourceOf(keyframe), estimate, true, ignored);
    if (!o.ok) {
      countReason("loop rejected: " + o.reason);
      logger().debug("keyframe_graph: loop {} -> {} rejected: {} ({})", c.keyframe, keyframe,
                     o.reason, o.detail);
      continue;
    }
    PoseEdge e;
    e.from = node(c.keyframe);
    e.to = node(keyframe);
    e.T_from_to = orthonormalized(o.T_keyframe_camera);
    e.information = o.information;
    e.kind = EdgeKind::kLoopClosure;
    graph_.addEdge(e);
    loop_edges_.emplace(c.keyframe, keyframe);
    ++stats_.loop_closures_accepted;
    loops_since_optimize_ = true;
    logger().debug("keyframe_graph: loop {} -> {} accepted (fitness {:.2f}, {:.2f} m apart)",
                   c.keyframe, keyframe, o.fitness, c.distance_m);
  }
}

bool KeyframeGraphBuilder::pruneLoopEdges() {
  auto& edges = graph_.mutableEdges();
  const auto before = edges.size();
  std::size_t dense_removed = 0;
  edges.erase(std::remove_if(edges.begin(), edges.end(),
                             [&](const PoseEdge& e) {
                               if (!loop_edges_.count({e.from.index, e.to.index})) return false;
                               const Eigen::Isometry3d err = e.T_from_to.inverse() *
                                                             worldPose(e.from.index).inverse() *
                                                             worldPose(e.to.index);
                               const bool bad =
                                   err.translation().norm() > p_.loop_max_residual_m ||
                                   rotationAngle(err) * kDegPerRad > p_.loop_max_residual_deg;
                               if (bad) {
                                 loop_edges_.erase({e.from.index, e.to.index});
                                 if (dense_edges_.erase({e.from.index, e.to.index}) > 0)
                                   ++dense_removed;
                               }
                               return bad;
                             }),
              edges.end());
  const std::size_t removed = before - edges.size();
  stats_.loop_closures_removed += removed - dense_removed;
  stats_.loop_closures_accepted -= removed - dense_removed;
  stats_.dense_edges_removed += dense_removed;
  stats_.dense_edges_accepted -= dense_removed;
  return removed > 0;
}

void KeyframeGraphBuilder::optimize() {
  if (graph_.nodeCount() < 2) return;
  for (int round = 0; round < 3; ++round) {
    ScopedTimer timer(stats_.times["optimize"]);
    const PoseGraph backup = graph_;
    const OptimizeResult r = optimizer_->optimize(graph_);
    optimize_ms_ += timer.elapsedMs();
    ++stats_.optimizations;
    if (!r.usable) {
      logger().warn("keyframe_graph: optimization not usable ({}); keeping the poses", r.reason);
      graph_ = backup;
      break;
    }
    if (!pruneLoopEdges()) break;  // consistent: done; else re-optimize without the outliers
  }
  keyframes_since_optimize_ = 0;
  loops_since_optimize_ = false;
}

// --- per frame -------------------------------------------------------------------------------

TrackResult KeyframeGraphBuilder::doAddFrame(const Frame& frame) {
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = threadCpuMs();
  frame_times_ = PhaseTimes{};
  optimize_ms_ = 0.0;
  TrackResult result = processFrame(frame);
  stats_.times["frame_cpu"].add(threadCpuMs() - cpu_start);
  const double total = msSince(start);
  stats_.times["frame"].add(total);
  stats_.times["graph"].add(std::max(0.0, total - frame_times_.total_ms() - optimize_ms_));
  return result;
}

TrackResult KeyframeGraphBuilder::processFrame(const Frame& frame) {
  finished_ = false;
  ++stats_.frames;
  const auto skip = [&](const std::string& reason) {
    ++stats_.skipped;
    countReason("skipped: " + reason);
    TrackResult r;
    r.status = TrackResult::Status::kSkipped;
    r.reason = reason;
    return r;
  };
  const bool repeated =
      last_sequence_ && frame.sequence == *last_sequence_ && frame.timestamp_s == last_timestamp_s_;
  last_sequence_ = frame.sequence;
  last_timestamp_s_ = frame.timestamp_s;
  if (repeated) return skip("repeated frame");
  if (frame.depth.empty()) return skip("no depth");

  Cached c;
  c.features = keypoints_->extract(frame);
  c.refiner = refiner_->prepare(frame);
  frame_times_.features_ms = c.features.extract_ms;
  frame_times_.refine_ms = c.refiner.prepareMs();
  if (c.refiner.status() != RegistrationStatus::kOk) {
    recordFrontEnd();
    return skip("no depth");
  }
  if (c.features.status != RegistrationStatus::kOk)
    countReason("features: " + reasonOf(c.features.status));

  TrackResult result;
  if (keyframes_.empty()) {
    Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
    if (p_.origin == OriginMode::kGroundTruth && frame.T_world_camera_gt)
      origin = *frame.T_world_camera_gt;
    const std::int64_t k =
        addKeyframe(frame, std::move(c), origin, std::nullopt, {}, Matrix6d::Identity(), {});
    trajectory_.push_back({frame.timestamp_s, k, Eigen::Isometry3d::Identity()});
    last_pose_ = trajectory_.back();
    recordFrontEnd();
    ++stats_.tracked;
    result.status = TrackResult::Status::kNewKeyframe;
    result.T_world_camera = origin;
    result.keyframe_index = k;
    result.reference_keyframe = k;
    return result;
  }
  result = track(frame, std::move(c));
  if (result.hasPose()) ++stats_.tracked;
  return result;
}

void KeyframeGraphBuilder::recordFrontEnd() {
  stats_.times["features"].add(frame_times_.features_ms);
  stats_.times["matching"].add(frame_times_.matching_ms);
  stats_.times["ransac"].add(frame_times_.ransac_ms);
  stats_.times["refine"].add(frame_times_.refine_ms);
  stats_.times["frontend"].add(frame_times_.features_ms + frame_times_.matching_ms +
                               frame_times_.ransac_ms + frame_times_.refine_ms);
}

std::optional<Eigen::Isometry3d> KeyframeGraphBuilder::motionGuess(std::int64_t keyframe) const {
  if (!last_pose_) return std::nullopt;
  Eigen::Isometry3d T_world = worldPose(last_pose_->keyframe) * last_pose_->T_keyframe_camera;
  if (velocity_) T_world = T_world * *velocity_;
  return worldPose(keyframe).inverse() * T_world;
}

TrackResult KeyframeGraphBuilder::track(const Frame& frame, Cached c) {
  Odometry o =
      registerAgainst(reference_, sourceOf(c), motionGuess(reference_), false, frame_times_);
  if (!o.ok && last_ && last_->keyframe == reference_) {
    // The frame left its keyframe behind: the last tracked frame becomes a keyframe (it is
    // registered already), and the frame is tracked against it.
    Candidate prev = std::move(*last_);
    last_.reset();
    const Eigen::Isometry3d T_world = worldPose(prev.keyframe) * prev.T_keyframe_camera;
    const std::int64_t k =
        addKeyframe(prev.frame, std::move(prev.cached), T_world, prev.keyframe,
                    prev.T_keyframe_camera, prev.information, EdgeKind::kOdometry);
    trajectory_[prev.trajectory_index] = {prev.frame.timestamp_s, k, Eigen::Isometry3d::Identity()};
    if (last_pose_ && last_pose_->timestamp_s == prev.frame.timestamp_s)
      last_pose_ = trajectory_[prev.trajectory_index];
    searchLoops(k, p_.loop.max_candidates);
    o = registerAgainst(k, sourceOf(c), motionGuess(k), false, frame_times_);
  }
  if (!o.ok) {
    recordFrontEnd();
    ++stats_.tracking_failures;
    return relocalise(frame, std::move(c), o.reason);
  }
  recordFrontEnd();
  lost_in_a_row_ = 0;
  logger().debug(
      "keyframe_graph: frame {} ({:.3f} s) against keyframe {}: {} ({} of {} keypoints "
      "lifted, {} inliers, fitness {:.3f}, {})",
      frame.sequence, frame.timestamp_s, reference_,
      o.from_keypoints ? "keypoints" : "motion model", c.features.size(), c.features.detected,
      o.keypoint_inliers, o.fitness, describePose(o.T_keyframe_camera));

  const Eigen::Isometry3d T_world_camera = worldPose(reference_) * o.T_keyframe_camera;
  if (last_pose_) {
    const Eigen::Isometry3d T_world_last =
        worldPose(last_pose_->keyframe) * last_pose_->T_keyframe_camera;
    velocity_ = T_world_last.inverse() * T_world_camera;
  }
  TrackResult result;
  result.T_world_camera = T_world_camera;
  const bool keyframe =
      o.T_keyframe_camera.translation().norm() > p_.keyframe_translation_m ||
      rotationAngle(o.T_keyframe_camera) * kDegPerRad > p_.keyframe_rotation_deg ||
      o.fitness < p_.keyframe_min_overlap ||
      (p_.keyframe_min_inlier_ratio > 0 && o.inlier_ratio < p_.keyframe_min_inlier_ratio);
  if (keyframe) {
    const std::int64_t from = reference_;
    const std::int64_t k = addKeyframe(frame, std::move(c), T_world_camera, from,
                                       o.T_keyframe_camera, o.information, EdgeKind::kOdometry);
    last_.reset();
    trajectory_.push_back({frame.timestamp_s, k, Eigen::Isometry3d::Identity()});
    last_pose_ = trajectory_.back();
    searchLoops(k, p_.loop.max_candidates);
    maybeOptimize();
    result.status = TrackResult::Status::kNewKeyframe;
    result.keyframe_index = k;
    result.reference_keyframe = k;
    result.T_world_camera = worldPose(k);
    return result;
  }
  trajectory_.push_back({frame.timestamp_s, reference_, o.T_keyframe_camera});
  last_pose_ = trajectory_.back();
  auto cand = std::make_unique<Candidate>();
  cand->frame = frame;
  cand->cached = std::move(c);
  cand->keyframe = reference_;
  cand->T_keyframe_camera = o.T_keyframe_camera;
  cand->information = o.information;
  cand->trajectory_index = trajectory_.size() - 1;
  last_ = std::move(cand);
  result.status = TrackResult::Status::kTracked;
  result.reference_keyframe = reference_;
  return result;
}

void KeyframeGraphBuilder::maybeOptimize() {
  if (p_.optimize_every > 0 && keyframes_since_optimize_ >= p_.optimize_every &&
      loops_since_optimize_)
    optimize();
}

std::vector<std::pair<std::int64_t, bool>> KeyframeGraphBuilder::relocaliseOrder(
    const Cached& c) const {
  // Recent keyframes first (with the motion model), then any keyframe near the last pose or
  // looking alike (keypoints required, loop-closure thresholds).
  std::vector<std::pair<std::int64_t, bool>> order;  // keyframe, is_loop
  const auto newest = static_cast<std::int64_t>(keyframes_.size()) - 1;
  for (std::int64_t k = newest; k >= 0 && k > newest - p_.relocalise_recent; --k)
    if (k != reference_) order.emplace_back(k, false);
  if (p_.relocalise_candidates <= 0) return order;
  LoopSearchParams lp = p_.loop;
  lp.max_candidates = p_.relocalise_candidates;
  lp.skip_recent = std::max(0, p_.relocalise_recent - 1);
  lp.appearance_candidates = std::max(1, p_.relocalise_candidates / 2);
  std::map<std::int64_t, Eigen::Isometry3d> poses;
  for (const auto& [id, n] : graph_.nodes())
    if (id.robot == robotId()) poses[id.index] = n.T_world_node;
  const Eigen::Isometry3d T_world_last =
      last_pose_ ? worldPose(last_pose_->keyframe) * last_pose_->T_keyframe_camera
                 : worldPose(reference_);
  std::vector<std::int64_t> exclude{reference_};
  for (const auto& [k, loop] : order) exclude.push_back(k);
  for (const LoopCandidate& cand :
       findLoopCandidates(newest + 1, T_world_last, poses, appearance_,
                          appearance_.histogram(c.features), lp, exclude))
    order.emplace_back(cand.keyframe, true);
  return order;
}

TrackResult KeyframeGraphBuilder::relocalise(const Frame& frame, Cached c, const std::string& why) {
  ScopedTimer timer(stats_.times["relocalise"]);
  countReason("tracking failure: " + why);
  const auto newest = static_cast<std::int64_t>(keyframes_.size()) - 1;
  PhaseTimes times;
  for (const auto& [k, is_loop] : relocaliseOrder(c)) {
    const Odometry o =
        registerAgainst(k, sourceOf(c), is_loop ? std::nullopt : motionGuess(k), is_loop, times);
    if (!o.ok) continue;
    ++stats_.relocalisations;
    lost_in_a_row_ = 0;
    velocity_.reset();
    last_.reset();
    const Eigen::Isometry3d T_world_camera = worldPose(k) * o.T_keyframe_camera;
    const std::int64_t index =
        addKeyframe(frame, std::move(c), T_world_camera, k, o.T_keyframe_camera, o.information,
                    k == newest ? EdgeKind::kOdometry : EdgeKind::kLoopClosure);
    trajectory_.push_back({frame.timestamp_s, index, Eigen::Isometry3d::Identity()});
    last_pose_ = trajectory_.back();
    searchLoops(index, p_.loop.max_candidates);
    maybeOptimize();
    TrackResult r;
    r.status = TrackResult::Status::kRelocalised;
    r.reason = "relocalised against keyframe " + std::to_string(k) + " after: " + why;
    r.T_world_camera = worldPose(index);
    r.keyframe_index = index;
    r.reference_keyframe = index;
    return r;
  }

  ++lost_in_a_row_;
  last_.reset();
  velocity_.reset();
  if (p_.new_segment_after_lost > 0 && lost_in_a_row_ >= p_.new_segment_after_lost)
    return newSegment(frame, std::move(c));
  ++stats_.lost;
  countReason("lost: " + why);
  TrackResult r;
  r.status = TrackResult::Status::kLost;
  r.reason = why;
  return r;
}

/// Gives up on the old keyframes: continues from the last known pose, tied to the graph by a
/// weak edge so the optimizer keeps one connected graph.
TrackResult KeyframeGraphBuilder::newSegment(const Frame& frame, Cached c) {
  lost_in_a_row_ = 0;
  const Eigen::Isometry3d T_world_camera =
      last_pose_ ? worldPose(last_pose_->keyframe) * last_pose_->T_keyframe_camera
                 : worldPose(reference_);
  const std::int64_t from = reference_;
  const Eigen::Isometry3d T_from_to = worldPose(from).inverse() * T_world_camera;
  std::optional<std::int64_t> link;
  if (p_.new_segment_information > 0) link = from;
  const std::int64_t index =
      addKeyframe(frame, std::move(c), T_world_camera, link, T_from_to,
                  Matrix6d::Identity() * p_.new_segment_information, EdgeKind::kOdometry);
  trajectory_.push_back({frame.timestamp_s, index, Eigen::Isometry3d::Identity()});
  last_pose_ = trajectory_.back();
  countReason("new segment after lost tracking");
  TrackResult r;
  r.status = TrackResult::Status::kNewKeyframe;
  r.reason = "new segment after " + std::to_string(p_.new_segment_after_lost) + " lost frames";
  r.T_world_camera = T_world_camera;
  r.keyframe_index = index;
  r.reference_keyframe = index;
  return r;
}

void KeyframeGraphBuilder::doFinish() {
  if (finished_) return;
  for (std::int64_t k = 0; k < static_cast<std::int64_t>(keyframes_.size()); ++k)
    searchLoops(k, p_.final_pass_candidates);
  if (loops_since_optimize_ || stats_.optimizations == 0) optimize();
  densePass();
  finished_ = true;
}

void KeyframeGraphBuilder::densePass() {
  if (!(p_.dense_radius_m > 0) || keyframes_.size() < 3) return;
  ScopedTimer timer(stats_.times["dense_pass"]);
  std::set<std::pair<std::int64_t, std::int64_t>> connected;
  for (const auto& e : graph_.edges())
    if (e.from.robot == robotId() && e.to.robot == robotId())
      connected.emplace(std::min(e.from.index, e.to.index), std::max(e.from.index, e.to.index));
  const double cos_max = std::cos(p_.dense_max_angle_deg / kDegPerRad);
  const auto n = static_cast<std::int64_t>(keyframes_.size());
  std::size_t added = 0;
  for (std::int64_t j = 0; j < n; ++j) {
    const Eigen::Isometry3d T_j = worldPose(j);
    for (std::int64_t i = 0; i < j; ++i) {
      if (connected.count({i, j})) continue;
      const Eigen::Isometry3d T_i = worldPose(i);
      const Eigen::Isometry3d estimate = T_i.inverse() * T_j;
      if (estimate.translation().norm() > p_.dense_radius_m) continue;
      if (T_i.linear().col(2).dot(T_j.linear().col(2)) < cos_max) continue;
      ++stats_.dense_edges_proposed;
      const RefinerFrame target = refinerFrame(i);  // in this order: the cache's order is fixed
      const RefinerFrame source = refinerFrame(j);
      const RegistrationResult r = refiner_->refine(target, source, estimate);
      const GateCheck check = verifyRefinement(estimate, r, p_.dense_gate);
      if (!check.accepted()) {
        countReason(check.verdict == GateVerdict::kRefinerFailed
                        ? "dense rejected: " + reasonOf(r.status)
                    : check.verdict == GateVerdict::kLowOverlap
                        ? "dense rejected: refiner: low overlap"
                        : "dense rejected: refiner: far from the estimate");
        continue;
      }
      PoseEdge e;
      e.from = node(i);
      e.to = node(j);
      e.T_from_to = orthonormalized(r.T_target_source);
      e.information = usableInformation(r.information);
      e.kind = EdgeKind::kLoopClosure;
      graph_.addEdge(e);
      loop_edges_.emplace(i, j);
      dense_edges_.emplace(i, j);
      ++stats_.dense_edges_accepted;
      ++added;
    }
  }
  logger().debug("keyframe_graph: dense pass added {} edges", added);
  if (added > 0) optimize();
}

Trajectory KeyframeGraphBuilder::doTrajectory() const {
  Trajectory out;
  out.reserve(trajectory_.size());
  for (const TrackedPose& t : trajectory_)
    out.push_back({t.timestamp_s, worldPose(t.keyframe) * t.T_keyframe_camera});
  return out;
}

}  // namespace mapfuse::graph
