// One robot of a multi-robot pipeline (paper §III.A–C): its SLAM, its detector, and the link
// exchange that turns "I see robot B" (or "this place looks like one of B's keyframes") into a
// link-node. See multi_robot.hpp for the contract with peers.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/core/se3.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/eval/report.hpp"
#include "mapfuse/fusion/link_verifier.hpp"
#include "mapfuse/graph/graph_builder.hpp"
#include "mapfuse/io/grabber.hpp"
#include "mapfuse/pipeline/frame_queue.hpp"
#include "mapfuse/pipeline/multi_robot.hpp"
#include "mapfuse/pipeline/reports.hpp"
#include "mapfuse/registration/descriptor_match.hpp"
#include "mapfuse/registration/feature_set.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/refiner.hpp"
#if MAPFUSE_HAVE_DETECTION
#include "mapfuse/detection/detector.hpp"
#endif

namespace mapfuse {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Ratio-test matches of (at most `max_query` of) `query`'s descriptors in a peer's summary.
int appearanceMatches(const FeatureSet& query, const fusion::KeyframeSummary& s, double ratio,
                      int max_query) {
  if (query.extractor != s.extractor || query.descriptor_bytes != s.descriptor_bytes ||
      static_cast<int>(query.kind) != s.descriptor_kind || s.descriptor_bytes == 0)
    return 0;
  const std::size_t rows = s.descriptors.size() / static_cast<std::size_t>(s.descriptor_bytes);
  return countRatioTestMatches(query, s.descriptors.data(), rows, ratio, max_query);
}

/// A detection-triggered link must place the observed camera (T_world_observed) within
/// `gate_m` of where the detector saw the robot; "" when it does (or there is no such gate).
std::string detectionGateFailure(const Eigen::Isometry3d& T_world_observed,
                                 const std::optional<Eigen::Vector3d>& detected_in_world,
                                 double gate_m) {
  if (!detected_in_world || gate_m <= 0) return "";
  const double off = (T_world_observed.translation() - *detected_in_world).norm();
  return off > gate_m ? "places the robot " + std::to_string(off) + " m from the detection" : "";
}

/// A keyframe's depth alone, decoded from what the robot encoded.
DepthImage decodedDepth(const codec::EncodedKeyframe& e) {
  return codec::decodeDepth(e.depth.data(), e.depth.size(), e.depth_codec, e.depth_width,
                            e.depth_height, e.depth_units_per_metre);
}

/// The same size and the same bits (+0 and -0, NaNs compared as stored).
bool sameBits(const DepthImage& a, const DepthImage& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         std::memcmp(a.data(), b.data(), a.pixelCount() * sizeof(float)) == 0;
}

/// The outcome of one link exchange: the verified pair with the most inliers, or else the failed
/// attempt that came closest (the most inliers), whose reason the report keeps.
struct BestLink {
  bool ok = false;
  LinkAttempt attempt;
  fusion::LinkNode link;

  void failed(LinkAttempt a) {
    if (!ok && a.inliers >= attempt.inliers) attempt = std::move(a);
  }
  void verified(const LinkAttempt& a, fusion::LinkNode l) {
    if (ok && a.inliers <= attempt.inliers) return;
    ok = true;
    attempt = a;
    link = std::move(l);
  }
};

fusion::LinkNode linkNodeOf(const LinkAttempt& a, int own_robot,
                            const fusion::LinkVerification& v) {
  fusion::LinkNode link;
  link.observer = {own_robot, a.own_keyframe};
  link.observed = {a.peer, a.peer_keyframe};
  link.T_observer_observed = v.T_own_peer;
  link.information = v.information;
  link.cue = a.cue;
  link.timestamp_s = a.timestamp_s;
  link.inliers = v.inliers;
  link.rmse_m = v.rmse_m;
  return link;
}

}  // namespace

std::string LinkExchangeParams::validate() const {
  if (detect_every < 1) return "detect_every must be >= 1";
  if (!(mask_margin >= 0 && mask_margin <= 1)) return "mask_margin must be in 0..1";
  if (latest_keyframes < 1) return "latest_keyframes must be >= 1";
  if (own_keyframes < 0) return "own_keyframes must be >= 0 (0 = all)";
  if (request_interval_s < 0 || link_interval_s < 0 || empty_retry_s < 0)
    return "intervals must be >= 0";
  if (!(min_detection_range_m >= 0 && max_detection_range_m > min_detection_range_m))
    return "need 0 <= min_detection_range_m < max_detection_range_m";
  if (detection_gate_m < 0) return "detection_gate_m must be >= 0";
  if (summary_descriptors < 2) return "summary_descriptors must be >= 2";
  if (appearance_min_matches < 1) return "appearance_min_matches must be >= 1";
  if (!(appearance_ratio > 0 && appearance_ratio <= 1)) return "appearance_ratio must be in (0, 1]";
  if (appearance_candidates < 1) return "appearance_candidates must be >= 1";
  if (max_links_per_peer < 1) return "max_links_per_peer must be >= 1";
  if (const std::string why = gate.validate(); !why.empty()) return "gate." + why;
  if (gate.min_inliers < 3) return "gate.min_inliers must be >= 3";
  return "";
}

struct RobotRunner::OwnKeyframe {
  std::int64_t index = 0;
  double timestamp_s = 0.0;
  /// Extracted here only when the graph builder keeps none (else ownFeatures() reads its own).
  std::optional<FeatureSet> features;
  std::optional<RefinerFrame> refiner_frame;
};

struct RobotRunner::PeerState {
  double last_request_s = -kInf;
  double last_link_s = -kInf;
  int links = 0;
  std::int64_t next_summary = 0;
  std::vector<fusion::KeyframeSummary> summaries;
  std::set<std::int64_t> tried;  ///< peer keyframes already verified by appearance
  // Played at a speed:
  bool busy = false;          ///< a request to this peer is in flight
  double retry_at_s = -kInf;  ///< a detection asks no sooner (after an empty answer)
  /// Own keyframes (index, time) made while busy, for appearance, oldest first.
  std::deque<std::pair<std::int64_t, double>> waiting;
};

/// One request to a peer made from the link worker (played at a speed), what it was for, and
/// its answer.
struct RobotRunner::LinkRequest {
  int peer = 0;
  std::string cue;         ///< "detection" or "appearance"
  double t = 0.0;          ///< the robot's time when it asked
  bool summaries = false;  ///< a summary request (appearance), else a keyframe request
  fusion::SummaryRequest summary_request;
  fusion::KeyframeRequest keyframe_request;
  std::vector<std::int64_t> own_candidates;  ///< own keyframes to register the answer against
  std::optional<Eigen::Vector3d> detected_in_world;
  std::chrono::steady_clock::time_point posted;
  // The answer (worker thread, then the robot's thread).
  std::vector<fusion::KeyframeSummary> got_summaries;
  std::vector<codec::EncodedKeyframe> got_keyframes;
  double request_ms = 0.0;
  std::string unavailable;  ///< the peer could not be reached: why
  std::exception_ptr error;
};

RobotRunner::RobotRunner(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
                         int robot_id, fusion::Transport& transport)
    : cfg_(cfg), transport_(transport) {
  bool found = false;
  for (const auto& r : spec.robots) {
    if (r.id == robot_id) {
      spec_ = r;
      found = true;
    } else {
      peers_.push_back(r.id);
    }
  }
  if (!found) throw ConfigError("the pipeline has no robot with id " + std::to_string(robot_id));
  if (spec.poses != PoseSource::kSlam)
    throw ConfigError("multi-robot pipelines need `poses: slam` (each robot's own pose graph)");
  if (spec_.grabber.type.empty())
    throw ConfigError(spec_.name + " has no grabber (a simulated robot must be rendered first)");
  params_ = parseParams<LinkExchangeParams>(cfg, spec.links, "links");
  codec_ = parseCodecOptions(cfg, spec.codec);
  playback_ = parseParams<PlaybackParams>(cfg, spec.playback, "playback");
  slam_ = createSlam(cfg, registry, spec_);
  keypoints_ = registry.of<KeypointRegistration>().create(cfg, spec_.slam.keypoints);
  refiner_ = registry.of<Refiner>().create(cfg, spec_.slam.refiner);
  if (!spec.detector.type.empty()) {
#if MAPFUSE_HAVE_DETECTION
    detector_ = registry.of<Detector>().create(cfg, spec.detector);
#else
    throw UnavailableError("this build has no detection module; remove the `detector:` section");
#endif
  }
  grabber_ = registry.of<Grabber>().create(cfg, spec_.grabber);
  grabber_->setRobotId(spec_.id);
  transport_.registerRobot(spec_.id, this);
}

RobotRunner::~RobotRunner() {
  // Peers' calls waiting for this robot's progress return first; then the transport, which
  // waits for the calls in progress, stops calling this object.
  setProgress(kInf);
  transport_.registerRobot(spec_.id, nullptr);
  stopLinkWorker();
}

void RobotRunner::stopLinkWorker() {
  {
    std::lock_guard<std::mutex> lock(link_mutex_);
    link_stop_ = true;
  }
  link_cv_.notify_all();
  if (link_thread_.joinable()) link_thread_.join();
}

void RobotRunner::postRequest(std::shared_ptr<LinkRequest> request) {
  peer_state_.at(request->peer)->busy = true;
  request->posted = std::chrono::steady_clock::now();
  ++links_.async_requests;
  {
    std::lock_guard<std::mutex> lock(link_mutex_);
    if (!link_thread_.joinable()) link_thread_ = std::thread([this] { linkWorker(); });
    link_todo_.push_back(std::move(request));
    ++link_in_flight_;
  }
  link_cv_.notify_all();
}

void RobotRunner::linkWorker() {
  for (;;) {
    std::shared_ptr<LinkRequest> job;
    {
      std::unique_lock<std::mutex> lock(link_mutex_);
      link_cv_.wait(lock, [&] { return link_stop_ || !link_todo_.empty(); });
      if (link_stop_) return;
      job = std::move(link_todo_.front());
      link_todo_.pop_front();
    }
    const auto start = std::chrono::steady_clock::now();
    try {
      if (job->summaries)
        job->got_summaries = transport_.requestSummaries(job->summary_request);
      else
        job->got_keyframes = transport_.requestKeyframes(job->keyframe_request);
    } catch (const UnavailableError& e) {
      job->unavailable = e.what();
    } catch (...) {
      job->error = std::current_exception();
    }
    job->request_ms = msSince(start);
    {
      std::lock_guard<std::mutex> lock(link_mutex_);
      link_done_.push_back(std::move(job));
    }
    link_cv_.notify_all();
  }
}

void RobotRunner::collectAnswers(bool wait_all) {
  for (;;) {
    std::vector<std::shared_ptr<LinkRequest>> done;
    {
      std::unique_lock<std::mutex> lock(link_mutex_);
      if (wait_all)
        link_cv_.wait(lock, [&] { return !link_done_.empty() || link_in_flight_ == 0; });
      done.swap(link_done_);
      link_in_flight_ -= done.size();
    }
    if (done.empty()) return;
    for (const auto& answer : done) {
      if (answer->error) std::rethrow_exception(answer->error);
      handleAnswer(*answer);
    }
    if (!wait_all) return;
  }
}

void RobotRunner::handleAnswer(LinkRequest& a) {
  PeerState& ps = *peer_state_.at(a.peer);
  ps.busy = false;
  links_.times["answer_wait"].add(msSince(a.posted));
  if (!a.unavailable.empty()) {
    logger().warn("{}: robot {} did not answer: {}", spec_.name, a.peer, a.unavailable);
    startWaiting(a.peer);
    return;
  }
  if (a.summaries) {
    links_.summaries_received += a.got_summaries.size();
    for (auto& got : a.got_summaries) {
      ps.next_summary = std::max(ps.next_summary, got.index + 1);
      ps.summaries.push_back(std::move(got));
    }
    const std::int64_t index = a.own_candidates.front();
    if (ps.links < params_.max_links_per_peer && a.t - ps.last_link_s >= params_.link_interval_s) {
      const FeatureSet& mine = ownFeatures(index);
      std::vector<std::pair<int, std::int64_t>> scored;
      for (const auto& sm : ps.summaries) {
        if (ps.tried.count(sm.index)) continue;
        const int m =
            appearanceMatches(mine, sm, params_.appearance_ratio, params_.summary_descriptors);
        if (m >= params_.appearance_min_matches) scored.emplace_back(m, sm.index);
      }
      if (!scored.empty()) {
        std::sort(scored.begin(), scored.end(), [](const auto& x, const auto& y) {
          return x.first != y.first ? x.first > y.first : x.second < y.second;
        });
        auto next = std::make_shared<LinkRequest>();
        next->peer = a.peer;
        next->cue = "appearance";
        next->t = a.t;
        next->own_candidates = {index};
        fusion::KeyframeRequest& r = next->keyframe_request;
        r.requester = spec_.id;
        r.target = a.peer;
        r.up_to_time_s = a.t;
        for (std::size_t i = 0;
             i < scored.size() && static_cast<int>(i) < params_.appearance_candidates; ++i) {
          r.indices.push_back(scored[i].second);
          ps.tried.insert(scored[i].second);
        }
        postRequest(std::move(next));
        return;
      }
    }
    startWaiting(a.peer);
    return;
  }
  links_.times["request"].add(a.request_ms);
  ++links_.requests;
  links_.keyframes_received += a.got_keyframes.size();
  if (a.got_keyframes.empty()) {
    ++links_.empty_answers;
    if (a.cue == "detection") ps.retry_at_s = now_s_ + params_.empty_retry_s;
  } else {
    if (a.cue == "detection")
      logger().debug("{}: asked robot {} at t={:.2f} s, {} keyframes back at t={:.2f} s",
                     spec_.name, a.peer, a.t, a.got_keyframes.size(), now_s_);
    tryLink(a.cue, a.peer, a.t, a.got_keyframes, a.own_candidates, a.detected_in_world);
  }
  startWaiting(a.peer);
}

void RobotRunner::postSummaryRequest(int peer, std::int64_t index, double t) {
  auto request = std::make_shared<LinkRequest>();
  request->peer = peer;
  request->cue = "appearance";
  request->t = t;
  request->summaries = true;
  request->own_candidates = {index};
  fusion::SummaryRequest& sr = request->summary_request;
  sr.requester = spec_.id;
  sr.target = peer;
  sr.up_to_time_s = t;
  sr.first_index = peer_state_.at(peer)->next_summary;
  postRequest(std::move(request));
}

void RobotRunner::startWaiting(int peer) {
  PeerState& ps = *peer_state_.at(peer);
  if (ps.busy || ps.waiting.empty()) return;
  if (ps.links >= params_.max_links_per_peer) {
    ps.waiting.clear();
    return;
  }
  const auto [index, t] = ps.waiting.front();
  ps.waiting.pop_front();
  postSummaryRequest(peer, index, t);
}

void RobotRunner::setProgress(double t) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    progress_s_ = std::max(progress_s_, t);
  }
  progressed_.notify_all();
}

void RobotRunner::run(bool progress_bar) {
  logger().info("{}: {}", spec_.name, grabber_->describe());
  const std::size_t total = grabber_->size().value_or(0);
  try {
    std::size_t n = 0;
    const auto start = std::chrono::steady_clock::now();
    while (step()) {
      ++n;
      if (progress_bar && n % 100 == 0) {
        logger().info("{}: {}{} frames, {} keyframes, {} links ({:.1f} frames/s)", spec_.name, n,
                      total ? "/" + std::to_string(total) : std::string(),
                      slam_->keyframes().size(), links_.links_accepted,
                      1000.0 * static_cast<double>(n) / std::max(1.0, msSince(start)));
      }
    }
    finish();
  } catch (...) {
    setProgress(kInf);  // peers waiting for this robot must not wait forever
    throw;
  }
}

bool RobotRunner::step() {
  if (!queue_) queue_ = std::make_unique<FrameQueue>(*grabber_, 8, playback_);
  for (;;) {
    GrabResult g = queue_->pop();
    if (g.status == GrabResult::Status::kEnd) {
      setProgress(kInf);
      return false;
    }
    if (g.status == GrabResult::Status::kSkipped) {
      ++skipped_[g.reason.empty() ? "skipped by the grabber" : g.reason];
      continue;
    }
    processFrame(g.frame);
    return true;
  }
}

void RobotRunner::processFrame(const Frame& input) {
  setProgress(input.timestamp_s);
  now_s_ = input.timestamp_s;
  ++frames_read_;
  if (input.T_world_camera_gt)
    ground_truth_.push_back({input.timestamp_s, *input.T_world_camera_gt});
    // The detector runs first: its boxes mask the other robots out of what SLAM and the map see.
#if MAPFUSE_HAVE_DETECTION
  std::optional<DetectionResult> detected;
  const bool run_detector =
      detector_ && !peers_.empty() &&
      (params_.mask_detections ||
       (params_.detection && frames_read_ % static_cast<std::size_t>(params_.detect_every) == 0));
  if (run_detector) {
    detected = detector_->detect(input);
    ++links_.detector_runs;
    links_.times["detect"].add(detected->ms);
  }
  Frame masked;
  const bool mask = detected && params_.mask_detections && !detected->detections.empty();
  if (mask) {
    masked = input;
    const double sx = input.color.empty() ? 1.0 : double(input.depth.width()) / input.color.width();
    const double sy =
        input.color.empty() ? 1.0 : double(input.depth.height()) / input.color.height();
    for (const Detection& d : detected->detections) {
      const double mx = params_.mask_margin * d.width, my = params_.mask_margin * d.height;
      const int u0 = std::max(0, static_cast<int>(std::floor((d.x - mx) * sx)));
      const int v0 = std::max(0, static_cast<int>(std::floor((d.y - my) * sy)));
      const int u1 =
          std::min(masked.depth.width(), static_cast<int>(std::ceil((d.x + d.width + mx) * sx)));
      const int v1 =
          std::min(masked.depth.height(), static_cast<int>(std::ceil((d.y + d.height + my) * sy)));
      for (int v = v0; v < v1; ++v)
        for (int u = u0; u < u1; ++u) masked.depth.at(u, v) = 0.0f;
    }
    ++links_.masked_frames;
  }
  const Frame& frame = mask ? masked : input;
#else
  const Frame& frame = input;
#endif
  const TrackResult t = slam_->addFrame(frame);
  if (!t.hasPose()) {
    ++skipped_[std::string(toString(t.status)) + ": " + t.reason];
  } else if (t.reference_keyframe) {
    reference_keyframe_[frame.timestamp_s] = *t.reference_keyframe;
  }
  // New keyframes are events: each goes to the server as it is made, then the graph that
  // holds it (or a graph its SLAM changed: a new loop closure, a removed one).
  std::vector<std::int64_t> new_keyframes;
  for (auto i = static_cast<std::int64_t>(encoded_.size());
       i < static_cast<std::int64_t>(slam_->keyframes().size()); ++i) {
    keepKeyframe(i, slam_->keyframes()[static_cast<std::size_t>(i)].frame);
    new_keyframes.push_back(i);
  }
#if MAPFUSE_HAVE_DETECTION
  if (detected && params_.detection && t.hasPose() &&
      frames_read_ % static_cast<std::size_t>(params_.detect_every) == 0 &&
      !detected->detections.empty()) {
    ++links_.detections;
    onDetection(frame, *detected, t.T_world_camera);
  }
#endif
  if (paced()) collectAnswers(false);  // link-nodes from answers that are back
  if (params_.appearance && !peers_.empty())
    for (std::int64_t k : new_keyframes) onNewKeyframe(k, frame.timestamp_s);
  // Then what changed in the graph goes after the keyframes: the new nodes, the poses and edges
  // its SLAM changed (a loop closure, a removed one), the link-nodes found at this frame.
  if (!new_keyframes.empty() || slam_->graph().edgeCount() != streamed_.graph.edgeCount() ||
      link_nodes_.size() != streamed_.links.size() ||
      static_cast<std::int64_t>(slam_->stats().lost) != streamed_.frames_lost)
    streamGraph();
}

void RobotRunner::keepKeyframe(std::int64_t index, const Frame& frame) {
  const auto start = std::chrono::steady_clock::now();
  Keyframe kf;
  kf.robot_id = spec_.id;
  kf.index = index;
  kf.frame = frame;
  codec::EncodedKeyframe encoded = codec::encodeKeyframe(kf, codec_);
  links_.times["encode"].add(msSince(start));

  auto own = std::make_unique<OwnKeyframe>();
  own->index = index;
  own->timestamp_s = frame.timestamp_s;
  // The graph builder extracted them with the same stage (slam.keypoints) already.
  if (!slam_->keyframeFeatures(index)) own->features = keypoints_->extract(frame);
  own_[index] = std::move(own);
  const FeatureSet& features = ownFeatures(index);
  fusion::KeyframeSummary s;
  s.robot_id = spec_.id;
  s.index = index;
  s.timestamp_s = frame.timestamp_s;
  s.extractor = features.extractor;
  s.descriptor_kind = static_cast<int>(features.kind);
  s.descriptor_bytes = features.descriptor_bytes;
  const std::size_t rows =
      std::min(features.size(), static_cast<std::size_t>(params_.summary_descriptors));
  s.descriptors.assign(
      features.descriptors.begin(),
      features.descriptors.begin() + static_cast<std::ptrdiff_t>(rows * features.descriptor_bytes));
  // Encoded now: the builder registers against its own cache, and may drop its refiner frame
  // too when the depth can be read back from what was encoded, to the bit.
  GraphBuilder::DepthReload reload;
  const auto check_start = std::chrono::steady_clock::now();
  if (sameBits(decodedDepth(encoded), frame.depth))
    reload = [this, index] {
      const codec::EncodedKeyframe* e = nullptr;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        e = &encoded_.at(static_cast<std::size_t>(index));
      }
      return decodedDepth(*e);  // encoded_ grows on this thread only, the builder's
    };
  links_.times["depth_check"].add(msSince(check_start));
  fusion::StreamEntry entry;
  entry.kind = fusion::StreamEntry::Kind::kKeyframe;
  entry.keyframe = encoded;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    encoded_.push_back(std::move(encoded));
    summaries_.push_back(std::move(s));
  }
  slam_->releaseImages(index, std::move(reload));  // `frame` is the builder's: last use above
  stream(std::move(entry));
}

void RobotRunner::stream(fusion::StreamEntry entry) {
  entry.robot = spec_.id;
  entry.seq = stream_seq_++;
  entry.made_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::steady_clock::now().time_since_epoch())
                      .count();
  transport_.stream(entry);
}

void RobotRunner::streamGraph() {
  fusion::RobotMap now = currentMap();
  fusion::StreamEntry entry;
  entry.kind = fusion::StreamEntry::Kind::kGraph;
  entry.delta = fusion::diffMaps(streamed_, now);
  if (entry.delta.empty()) return;
  streamed_ = std::move(now);
  streamed_frame_.clear();
  for (std::size_t i = 0; i < streamed_.frames.size(); ++i)
    streamed_frame_[streamed_.frames[i].timestamp_s] = i;
  stream(std::move(entry));
}

const FeatureSet& RobotRunner::ownFeatures(std::int64_t index) {
  const OwnKeyframe& o = *own_.at(index);
  if (o.features) return *o.features;
  return *slam_->keyframeFeatures(index);  // the builder keeps them for its life
}

RefinerFrame RobotRunner::ownRefinerFrame(std::int64_t index) {
  // The graph builder prepared it with the same stage (slam.refiner) already.
  RefinerFrame built = slam_->keyframeRefinerFrame(index);
  if (!built.refiner().empty()) return built;
  OwnKeyframe& o = *own_.at(index);
  if (!o.refiner_frame)
    o.refiner_frame = refiner_->prepare(slam_->keyframes()[static_cast<std::size_t>(index)].frame);
  return *o.refiner_frame;
}

void RobotRunner::onDetection(const Frame& frame, const DetectionResult& d,
                              const Eigen::Isometry3d& T_world_camera) {
#if MAPFUSE_HAVE_DETECTION
  const Detection& best = d.detections.front();
  std::optional<Eigen::Vector3d> where;
  if (best.has_position) {
    const double range = best.position_camera.norm();
    if (range < params_.min_detection_range_m || range > params_.max_detection_range_m) return;
    where = T_world_camera * best.position_camera;
  }
  std::vector<int> targets;
  if (best.robot_id > 0 && std::find(peers_.begin(), peers_.end(), best.robot_id) != peers_.end())
    targets = {best.robot_id};
  else
    targets = peers_;
  const double t = frame.timestamp_s;
  for (int peer : targets) {
    auto& ps = peer_state_[peer];
    if (!ps) ps = std::make_unique<PeerState>();
    if (ps->links >= params_.max_links_per_peer) continue;
    if (paced() && (ps->busy || t < ps->retry_at_s)) continue;
    if (t - ps->last_request_s < params_.request_interval_s) continue;
    if (t - ps->last_link_s < params_.link_interval_s) continue;
    ps->last_request_s = t;
    fusion::KeyframeRequest r;
    r.requester = spec_.id;
    r.target = peer;
    r.up_to_time_s = t;
    r.latest = params_.latest_keyframes;
    if (paced()) {  // the answer is registered when it is back (collectAnswers)
      auto request = std::make_shared<LinkRequest>();
      request->peer = peer;
      request->cue = "detection";
      request->t = t;
      request->keyframe_request = r;
      for (auto it = own_.rbegin(); it != own_.rend(); ++it) {
        request->own_candidates.push_back(it->first);
        if (params_.own_keyframes > 0 &&
            static_cast<int>(request->own_candidates.size()) >= params_.own_keyframes)
          break;
      }
      request->detected_in_world = where;
      postRequest(std::move(request));
      continue;
    }
    const std::optional<std::vector<codec::EncodedKeyframe>> answer = requestKeyframes(r);
    if (!answer) continue;
    const std::vector<codec::EncodedKeyframe>& received = *answer;
    if (received.empty()) {  // it had made none before t: ask again at the next detection
      ps->last_request_s = -kInf;
      continue;
    }
    std::vector<std::int64_t> own;
    for (auto it = own_.rbegin(); it != own_.rend(); ++it) {
      own.push_back(it->first);
      if (params_.own_keyframes > 0 && static_cast<int>(own.size()) >= params_.own_keyframes) break;
    }
    logger().debug("{}: sees a robot {:.2f} m away at t={:.2f} s; asked robot {} for {} keyframes",
                   spec_.name, best.has_position ? best.position_camera.norm() : -1.0, t, peer,
                   received.size());
    tryLink("detection", peer, t, received, own, where);
  }
#else
  (void)frame;
  (void)d;
  (void)T_world_camera;
#endif
}

void RobotRunner::onNewKeyframe(std::int64_t index, double t) {
  const FeatureSet& mine = ownFeatures(index);
  if (!mine.empty() && mine.status == RegistrationStatus::kOk)
    for (int peer : peers_) {
      auto& ps = peer_state_[peer];
      if (!ps) ps = std::make_unique<PeerState>();
      if (ps->links >= params_.max_links_per_peer) continue;
      if (paced()) {  // through the worker: one request to a peer at a time
        if (ps->busy)
          ps->waiting.emplace_back(index, t);
        else
          postSummaryRequest(peer, index, t);
        continue;
      }
      fusion::SummaryRequest sr;
      sr.requester = spec_.id;
      sr.target = peer;
      sr.up_to_time_s = t;
      sr.first_index = ps->next_summary;
      try {
        auto got = transport_.requestSummaries(sr);
        links_.summaries_received += got.size();
        for (auto& s : got) {
          ps->next_summary = std::max(ps->next_summary, s.index + 1);
          ps->summaries.push_back(std::move(s));
        }
      } catch (const UnavailableError& e) {
        logger().warn("{}: robot {} did not answer: {}", spec_.name, peer, e.what());
        continue;
      }
      if (t - ps->last_link_s < params_.link_interval_s) continue;
      std::vector<std::pair<int, std::int64_t>> scored;
      for (const auto& s : ps->summaries) {
        if (ps->tried.count(s.index)) continue;
        const int m =
            appearanceMatches(mine, s, params_.appearance_ratio, params_.summary_descriptors);
        if (m >= params_.appearance_min_matches) scored.emplace_back(m, s.index);
      }
      if (scored.empty()) continue;
      std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) {
        return a.first != b.first ? a.first > b.first : a.second < b.second;
      });
      fusion::KeyframeRequest r;
      r.requester = spec_.id;
      r.target = peer;
      r.up_to_time_s = t;
      for (std::size_t i = 0;
           i < scored.size() && static_cast<int>(i) < params_.appearance_candidates; ++i) {
        r.indices.push_back(scored[i].second);
        ps->tried.insert(scored[i].second);
      }
      if (const auto received = requestKeyframes(r))
        tryLink("appearance", peer, t, *received, {index}, std::nullopt);
    }
}

std::optional<std::vector<codec::EncodedKeyframe>> RobotRunner::requestKeyframes(
    const fusion::KeyframeRequest& r) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<codec::EncodedKeyframe> received;
  try {
    received = transport_.requestKeyframes(r);
  } catch (const UnavailableError& e) {
    logger().warn("{}: robot {} did not answer: {}", spec_.name, r.target, e.what());
    return std::nullopt;
  }
  links_.times["request"].add(msSince(start));
  ++links_.requests;
  links_.keyframes_received += received.size();
  return received;
}

bool RobotRunner::tryLink(const std::string& cue, int peer, double t,
                          const std::vector<codec::EncodedKeyframe>& received,
                          const std::vector<std::int64_t>& own_candidates,
                          const std::optional<Eigen::Vector3d>& detected_in_world) {
  const auto start = std::chrono::steady_clock::now();
  BestLink best;
  best.attempt.reason = received.empty() ? "the robot had no keyframes yet" : "no pair registered";
  const fusion::LinkVerifier verifier(*keypoints_, *refiner_, params_.gate);
  for (const codec::EncodedKeyframe& e : received) {
    Keyframe pk;
    try {
      pk = codec::decodeKeyframe(e);
    } catch (const InputError& err) {
      LinkAttempt a;
      a.reason = std::string("corrupt keyframe: ") + err.what();
      best.failed(a);
      continue;
    }
    const FeatureSet pf = keypoints_->extract(pk.frame);
    std::optional<RefinerFrame> prf;
    const auto peerFrame = [&]() -> const RefinerFrame& {
      if (!prf) prf = refiner_->prepare(pk.frame);
      return *prf;
    };
    for (std::int64_t j : own_candidates) {
      ++links_.registrations;
      std::optional<RefinerFrame> own_frame;  // read only when the keypoints pass
      const auto ownFrame = [&]() -> const RefinerFrame& {
        if (!own_frame) own_frame = ownRefinerFrame(j);
        return *own_frame;
      };
      LinkAttempt a;
      a.timestamp_s = t;
      a.cue = cue;
      a.peer = peer;
      a.own_keyframe = j;
      a.peer_keyframe = pk.index;
      const fusion::LinkVerification v = verifier.verify(ownFeatures(j), ownFrame, pf, peerFrame);
      a.inliers = v.inliers;
      a.fitness = v.fitness;
      a.rmse_m = v.rmse_m;
      a.reason = v.reason;
      if (v.accepted()) {
        const std::string off_detection =
            detected_in_world ? detectionGateFailure(
                                    slam_->graph().node({spec_.id, j}).T_world_node * v.T_own_peer,
                                    detected_in_world, params_.detection_gate_m)
                              : std::string();
        if (off_detection.empty()) {
          a.accepted = true;
          a.reason = "verified";
          best.verified(a, linkNodeOf(a, spec_.id, v));
          continue;
        }
        a.reason = off_detection;
      }
      best.failed(a);
    }
  }
  links_.times["register"].add(msSince(start));
  links_.attempts.push_back(best.attempt);
  if (!best.ok) {
    logger().debug("{}: no link to robot {} ({}): {}", spec_.name, peer, cue, best.attempt.reason);
    return false;
  }
  addLink(best.link, peer, t);
  return true;
}

void RobotRunner::addLink(const fusion::LinkNode& link, int peer, double t) {
  auto& ps = peer_state_[peer];
  ++ps->links;
  ps->last_link_s = t;
  ++links_.links_accepted;
  link_nodes_.push_back(link);
  logger().info("{}: link-node {} -> {} ({}, {} inliers, rmse {:.4f} m) at t={:.2f} s", spec_.name,
                link.observer.str(), link.observed.str(), link.cue, link.inliers, link.rmse_m, t);
}

fusion::RobotMap RobotRunner::currentMap() const {
  fusion::RobotMap map;
  map.robot_id = spec_.id;
  map.name = spec_.name;
  map.graph = slam_->graph();
  map.links = link_nodes_;
  map.frames_lost = static_cast<std::int64_t>(slam_->stats().lost);
  std::map<double, Eigen::Isometry3d> gt;
  for (const auto& p : ground_truth_) gt[p.timestamp_s] = p.T_world_camera;
  for (const StampedPose& p : slam_->trajectory()) {
    auto ref = reference_keyframe_.find(p.timestamp_s);
    if (ref == reference_keyframe_.end() || !map.graph.hasNode({spec_.id, ref->second})) continue;
    fusion::FramePose f;
    f.timestamp_s = p.timestamp_s;
    f.keyframe = ref->second;
    f.T_keyframe_camera =
        map.graph.node({spec_.id, ref->second}).T_world_node.inverse() * p.T_world_camera;
    if (auto s = streamed_frame_.find(p.timestamp_s); s != streamed_frame_.end()) {
      const fusion::FramePose& sent = streamed_.frames[s->second];
      if (sent.keyframe == f.keyframe &&
          (sent.T_keyframe_camera.matrix() - f.T_keyframe_camera.matrix()).cwiseAbs().maxCoeff() <
              1e-9)
        f.T_keyframe_camera = sent.T_keyframe_camera;
    }
    if (auto g = gt.find(p.timestamp_s); g != gt.end()) {
      f.has_ground_truth = true;
      f.T_world_camera_gt = g->second;
    }
    map.frames.push_back(f);
  }
  return map;
}

void RobotRunner::finish() {
  if (finished_) return;
  finished_ = true;
  setProgress(kInf);
  if (paced()) collectAnswers(true);  // the requests in flight, and the links they give
  slam_->finish();
  // The robot keeps its map, and only counts the keyframes it uploads: the transport has them
  // (encoded_ stays for the peers still running).
  upload_.map = currentMap();
  fusion::RobotUpload upload;
  upload.map = upload_.map;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    upload.keyframes = encoded_;
  }
  keyframes_uploaded_ = upload.keyframes.size();
  keyframe_bytes_uploaded_ = 0;
  for (const auto& k : upload.keyframes) keyframe_bytes_uploaded_ += k.bytes();
  // The log ends with the final graph (after the final optimization), then the end entry.
  streamGraph();
  fusion::StreamEntry end;
  end.kind = fusion::StreamEntry::Kind::kEnd;
  stream(std::move(end));
  transport_.upload(upload);
}

std::vector<codec::EncodedKeyframe> RobotRunner::provideKeyframes(
    const fusion::KeyframeRequest& r) {
  std::unique_lock<std::mutex> lock(mutex_);
  // Unpaced: as of the requester's time, once this robot has got there (deterministic). Played
  // at a speed: at once, what it has (the robots' recordings start at different times, so their
  // clocks are not comparable, and a real robot cannot wait either).
  if (!paced()) progressed_.wait(lock, [&] { return progress_s_ >= r.up_to_time_s; });
  const double as_of = paced() ? kInf : r.up_to_time_s;
  std::vector<codec::EncodedKeyframe> out;
  if (!r.indices.empty()) {
    for (std::int64_t i : r.indices)
      if (i >= 0 && i < static_cast<std::int64_t>(encoded_.size()) &&
          encoded_[static_cast<std::size_t>(i)].timestamp_s < as_of)
        out.push_back(encoded_[static_cast<std::size_t>(i)]);
    return out;
  }
  for (auto it = encoded_.rbegin();
       it != encoded_.rend() && static_cast<int>(out.size()) < r.latest; ++it)
    if (it->timestamp_s < as_of) out.push_back(*it);
  return out;  // newest first
}

std::vector<fusion::KeyframeSummary> RobotRunner::provideSummaries(
    const fusion::SummaryRequest& r) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!paced()) progressed_.wait(lock, [&] { return progress_s_ >= r.up_to_time_s; });
  const double as_of = paced() ? kInf : r.up_to_time_s;
  std::vector<fusion::KeyframeSummary> out;
  for (const auto& s : summaries_)
    if (s.index >= r.first_index && s.timestamp_s < as_of) out.push_back(s);
  return out;
}

nlohmann::json RobotRunner::report() const {
  nlohmann::json j;
  j["id"] = spec_.id;
  j["name"] = spec_.name;
  j["source"] = grabber_->describe();
  j["frames_read"] = frames_read_;
  std::size_t skipped = 0;
  for (const auto& kv : skipped_) skipped += kv.second;
  j["frames_skipped"] = skipped;
  j["skipped_reasons"] = skipped_;
  j["frames_dropped_live"] = queue_ ? queue_->dropped() : 0;
  j["slam"] = slamReport(slam_->stats());
  nlohmann::json attempts = nlohmann::json::array();
  for (const auto& a : links_.attempts)
    attempts.push_back({{"t_s", a.timestamp_s},
                        {"cue", a.cue},
                        {"peer", a.peer},
                        {"own_keyframe", a.own_keyframe},
                        {"peer_keyframe", a.peer_keyframe},
                        {"accepted", a.accepted},
                        {"reason", a.reason},
                        {"inliers", a.inliers},
                        {"fitness", a.fitness},
                        {"rmse_m", a.rmse_m}});
  j["links"] = {{"detector_runs", links_.detector_runs},
                {"frames_with_detection", links_.detections},
                {"frames_masked", links_.masked_frames},
                {"keyframe_requests", links_.requests},
                {"keyframes_received", links_.keyframes_received},
                {"summaries_received", links_.summaries_received},
                {"registrations", links_.registrations},
                {"links_found", links_.links_accepted},
                {"async_requests", links_.async_requests},
                {"empty_answers", links_.empty_answers},
                {"attempts", attempts},
                {"timing_ms", eval::timingToJson(links_.times)}};
  j["grabber_timing_ms"] = eval::timingToJson(grabber_->times());
  return j;
}

}  // namespace mapfuse
