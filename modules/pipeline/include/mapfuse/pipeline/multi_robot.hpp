#pragma once
// Several robots, one map (paper §III, Fig. 1; docs/fusion.md):
//
//   robot side  RobotRunner   grabber → SLAM → detector → link exchange → upload
//   server side FusionSession log entries → decode → fuse (eq. 1–5, link rejection, joint
//                             optimization) → refine → maps at the fused poses → outputs
//                             (fusion_session.hpp; live while the robots run: live_fusion.hpp)
//
// The same RobotRunner runs as a thread of `mapfuse run` (InProcessTransport) and as the process
// `mapfuse agent` (the net module's transport). Everything a robot says to another robot or to the
// server goes through fusion::Transport. Played as fast as it goes (playback.speed 0, the
// default) a robot's answers are deterministic: a request made at the requester's time t is
// answered with what the robot had made from frames before t, once it has got that far, and the
// requester waits for the answer. Played at a speed (real time) nobody waits, as on real robots:
// a robot answers at once with what it has made so far, and asks its peers from a worker thread
// (one request per peer at a time), adding the link-node when the answer is back.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "mapfuse/codec/keyframe_codec.hpp"
#include "mapfuse/core/config.hpp"
#include "mapfuse/core/params.hpp"
#include "mapfuse/core/registry.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/fusion/fuser.hpp"
#include "mapfuse/fusion/transport.hpp"
#include "mapfuse/pipeline/frame_queue.hpp"
#include "mapfuse/pipeline/fusion_session.hpp"
#include "mapfuse/pipeline/pipeline.hpp"
#include "mapfuse/registration/gate.hpp"

namespace mapfuse {

class Detector;
class Grabber;
class GraphBuilder;
class KeypointRegistration;
class Refiner;
struct FeatureSet;
struct DetectionResult;
struct RegistrationResult;
class RefinerFrame;

/// How a robot turns detections (paper §III.C) and appearance matches (beyond the paper) into
/// link-nodes. YAML: the pipeline's `links:` section.
struct LinkExchangeParams {
  bool detection = true;  ///< request keyframes when the detector sees a robot
  int detect_every = 1;   ///< run the detector on every n-th frame
  /// Other robots move: their pixels are removed (depth set invalid) before SLAM sees the frame,
  /// so a robot driving ahead cannot drag the odometry along, and maps show no robots.
  bool mask_detections = true;
  double mask_margin = 0.15;  ///< the detection box grows by this fraction on every side
  int latest_keyframes = 3;   ///< N: how many of the detected robot's latest keyframes to ask for
  /// The own keyframes the received ones are compared with, most recent first ("compares the
  /// received data with that at its own nodes until matching one of them"); 0 = all.
  int own_keyframes = 12;
  double request_interval_s = 1.0;  ///< after asking a robot, wait this long before asking again
  /// Played at a speed: after a robot answered a detection's request with no keyframes (it had
  /// made none yet), ask it again no sooner than this (robot time).
  double empty_retry_s = 2.0;
  double min_detection_range_m = 0.5;  ///< detections closer or farther are ignored
  double max_detection_range_m = 4.5;
  /// A detection-triggered link must put the observed keyframe's camera within this distance of
  /// where the detector saw the robot (a gate against wrong matches; 0 = no gate).
  double detection_gate_m = 1.5;
  bool appearance = false;          ///< also link on appearance matches between keyframes
  int summary_descriptors = 300;    ///< descriptors per keyframe summary sent to peers
  int appearance_min_matches = 45;  ///< ratio-test descriptor matches for a candidate
  double appearance_ratio = 0.8;    ///< Lowe's ratio for those matches
  int appearance_candidates = 1;    ///< peer keyframes verified per new own keyframe and peer
  double link_interval_s = 1.0;     ///< at most one accepted link per peer in this much time
  int max_links_per_peer = 20;      ///< stop linking a peer after this many accepted links
  /// A verified link (fusion/link_verifier.hpp): 30 keypoint RANSAC inliers, refiner fitness
  /// 0.3 and RMSE 2.5 cm, refined vs keypoint transform within 15 cm / 6 deg.
  RegistrationGate gate{30, 0.3, 0.025, 0.15, 6.0, false};

  template <class V>
  void visit(V& v) {
    v.param("detection", detection, "", "Request keyframes when the detector sees a robot.");
    v.param("detect_every", detect_every, "frames", "Run the detector on every n-th frame.");
    v.param("mask_detections", mask_detections, "",
            "Remove detected robots' pixels (depth) before SLAM and mapping (they move).");
    v.param("mask_margin", mask_margin, "",
            "Grow each detection box by this fraction on every side before masking.");
    v.param("latest_keyframes", latest_keyframes, "keyframes",
            "N: the detected robot's latest keyframes to request (paper §III.C).");
    v.param("own_keyframes", own_keyframes, "keyframes",
            "Own keyframes (most recent first) compared with the received ones; 0 = all.");
    v.param("request_interval_s", request_interval_s, "s",
            "After asking a robot for keyframes, wait this long before asking it again.");
    v.param("empty_retry_s", empty_retry_s, "s",
            "With playback at a speed: after an answer without keyframes, ask that robot again "
            "no sooner than this.");
    v.param("min_detection_range_m", min_detection_range_m, "m",
            "Detections closer than this are ignored.");
    v.param("max_detection_range_m", max_detection_range_m, "m",
            "Detections farther than this are ignored.");
    v.param("detection_gate_m", detection_gate_m, "m",
            "A detection-triggered link must place the observed camera within this distance of "
            "the detection (0 = no gate).");
    v.param("appearance", appearance, "",
            "Also link on appearance matches between own and peer keyframes (beyond the paper).");
    v.param("summary_descriptors", summary_descriptors, "",
            "Descriptors per keyframe summary sent to peers for appearance matching.");
    v.param("appearance_min_matches", appearance_min_matches, "",
            "Ratio-test descriptor matches that make a peer keyframe an appearance candidate.");
    v.param("appearance_ratio", appearance_ratio, "", "Lowe's ratio for those matches.");
    v.param("appearance_candidates", appearance_candidates, "",
            "Peer keyframes verified per new own keyframe and peer.");
    v.param("link_interval_s", link_interval_s, "s",
            "At most one accepted link per peer within this much time.");
    v.param("max_links_per_peer", max_links_per_peer, "", "Accepted links per peer at most.");
    v.section("gate", gate, "Verified link (the keypoint estimate is the guess)");
    v.deprecated("min_inliers", gate.min_inliers, "gate.min_inliers");
    v.deprecated("min_fitness", gate.min_fitness, "gate.min_fitness");
    v.deprecated("max_rmse_m", gate.max_rmse_m, "gate.max_rmse_m");
    v.deprecated("max_correction_m", gate.max_correction_m, "gate.max_correction_m");
    v.deprecated("max_correction_deg", gate.max_correction_deg, "gate.max_correction_deg");
  }
  std::string validate() const;
};

/// The pipeline's `codec:` section (keys depth, color, jpeg_quality, threads; null: the defaults).
/// Throws ConfigError naming the position for an unknown key, a wrong type or an invalid value.
codec::KeyframeCodecOptions parseCodecOptions(const Config& cfg, const YAML::Node& node);

/// One link attempt, for report.json.
struct LinkAttempt {
  double timestamp_s = 0.0;
  std::string cue;  ///< "detection" or "appearance"
  int peer = 0;
  std::int64_t own_keyframe = -1, peer_keyframe = -1;
  bool accepted = false;
  std::string reason;
  std::size_t inliers = 0;
  double fitness = 0.0, rmse_m = 0.0;
};

/// Counters of one robot's link exchange.
struct LinkStats {
  std::size_t detector_runs = 0;
  std::size_t detections = 0;     ///< frames with at least one verified detection
  std::size_t masked_frames = 0;  ///< frames whose detected robots were masked out
  std::size_t requests = 0;       ///< keyframe requests sent
  std::size_t keyframes_received = 0;
  std::size_t summaries_received = 0;
  std::size_t registrations = 0;  ///< own/peer keyframe pairs registered
  std::size_t links_accepted = 0;
  /// Played at a speed: requests made from the worker thread, and keyframe requests answered
  /// with no keyframes.
  std::size_t async_requests = 0;
  std::size_t empty_answers = 0;
  std::vector<LinkAttempt> attempts;  ///< the verified and the closest failed ones
  /// ms: detect, request, register, encode; played at a speed also `answer_wait` (a request
  /// posted to its answer handled on the robot's thread)
  StageTimes times;
};

/// One robot of a pipeline.
class RobotRunner : public fusion::KeyframeProvider {
 public:
  /// Builds the robot's stages (throws ConfigError for bad parameters) and registers it with the
  /// transport. `robot_id` must be one of the pipeline's robots.
  RobotRunner(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec, int robot_id,
              fusion::Transport& transport);
  ~RobotRunner() override;
  RobotRunner(const RobotRunner&) = delete;
  RobotRunner& operator=(const RobotRunner&) = delete;

  /// Every frame until the grabber ends, then finish(). With a progress bar when asked.
  void run(bool progress);
  /// Processes the next frame; false at the end of the sequence.
  bool step();
  /// Final optimization, then the upload to the server through the transport. Idempotent.
  void finish();

  int id() const { return spec_.id; }
  const RobotSpec& spec() const { return spec_; }
  /// The robot's map as uploaded (without its keyframes: the transport has them).
  const fusion::RobotUpload& upload() const { return upload_; }
  /// The keyframes it uploaded: how many, and their bytes (EncodedKeyframe::bytes()).
  std::size_t keyframesUploaded() const { return keyframes_uploaded_; }
  std::size_t keyframeBytesUploaded() const { return keyframe_bytes_uploaded_; }
  const LinkStats& linkStats() const { return links_; }
  nlohmann::json report() const;
  Trajectory groundTruth() const { return ground_truth_; }

  // KeyframeProvider: thread-safe. Unpaced: waits until this robot has reached the requester's
  // time and answers with what it made before it. Played at a speed: answers at once with every
  // keyframe (summary) it has made so far.
  std::vector<codec::EncodedKeyframe> provideKeyframes(const fusion::KeyframeRequest& r) override;
  std::vector<fusion::KeyframeSummary> provideSummaries(const fusion::SummaryRequest& r) override;

 private:
  struct OwnKeyframe;
  struct PeerState;
  struct Candidate;
  struct LinkRequest;

  /// Played at a speed (playback.speed > 0): link requests go through the worker thread.
  bool paced() const { return playback_.speed > 0; }
  /// Hands `request` to the worker (started on first use); the peer is busy until its answer.
  void postRequest(std::shared_ptr<LinkRequest> request);
  /// Handles the answers that are back (all requests in flight, and what they lead to, when
  /// `wait_all`).
  void collectAnswers(bool wait_all);
  void handleAnswer(LinkRequest& answer);
  /// Asks `peer` for its new summaries for own keyframe `index` made at `t` (appearance, paced).
  void postSummaryRequest(int peer, std::int64_t index, double t);
  /// The next own keyframe waiting for `peer` to be free, if any (appearance, paced).
  void startWaiting(int peer);
  void linkWorker();
  void stopLinkWorker();

  void setProgress(double t);
  void processFrame(const Frame& frame);
  void keepKeyframe(std::int64_t index, const Frame& frame);
  void onDetection(const Frame& frame, const DetectionResult& detections,
                   const Eigen::Isometry3d& T_world_camera);
  void onNewKeyframe(std::int64_t index, double t);
  /// Sends a keyframe request, counting and timing it; nullopt when the peer did not answer.
  std::optional<std::vector<codec::EncodedKeyframe>> requestKeyframes(
      const fusion::KeyframeRequest& r);
  /// Registers peer keyframes against own keyframes; adds the best verified one as a link-node.
  bool tryLink(const std::string& cue, int peer, double t,
               const std::vector<codec::EncodedKeyframe>& received,
               const std::vector<std::int64_t>& own_candidates,
               const std::optional<Eigen::Vector3d>& detected_in_world);
  /// Keeps a verified link-node of tryLink() and counts it for its peer.
  void addLink(const fusion::LinkNode& link, int peer, double t);
  const FeatureSet& ownFeatures(std::int64_t index);
  RefinerFrame ownRefinerFrame(std::int64_t index);
  /// The robot's graph, link-nodes and frame poses as they are now (an upload without images). A
  /// frame whose keyframe-relative pose differs from the one streamed last only by rounding
  /// (1e-9: it is recomputed through the keyframe's re-optimized pose) keeps the streamed value,
  /// so the deltas do not resend every frame after each optimization.
  fusion::RobotMap currentMap() const;
  /// Numbers and sends one entry of the robot's log (Transport::stream).
  void stream(fusion::StreamEntry entry);
  /// Streams what changed in the map since the last graph entry (nothing when nothing did).
  void streamGraph();

  const Config& cfg_;
  RobotSpec spec_;
  LinkExchangeParams params_;
  fusion::Transport& transport_;
  std::vector<int> peers_;
  std::unique_ptr<Grabber> grabber_;
  std::unique_ptr<FrameQueue> queue_;
  std::unique_ptr<GraphBuilder> slam_;
  std::unique_ptr<Detector> detector_;
  std::unique_ptr<KeypointRegistration> keypoints_;  ///< for links (the builder has its own)
  std::unique_ptr<Refiner> refiner_;
  codec::KeyframeCodecOptions codec_;
  PlaybackParams playback_;

  // Shared with provider calls from other threads.
  mutable std::mutex mutex_;
  std::condition_variable progressed_;
  double progress_s_ = -1e300;  ///< frames before this time are done (+inf at the end)
  std::vector<codec::EncodedKeyframe> encoded_;     ///< by node index
  std::vector<fusion::KeyframeSummary> summaries_;  ///< by node index

  // Robot thread only.
  std::map<std::int64_t, std::unique_ptr<OwnKeyframe>> own_;
  std::map<int, std::unique_ptr<PeerState>> peer_state_;
  std::vector<fusion::LinkNode> link_nodes_;
  std::map<double, std::int64_t> reference_keyframe_;  ///< frame time → keyframe it tracked against
  Trajectory ground_truth_;
  std::size_t frames_read_ = 0;
  std::map<std::string, std::size_t> skipped_;
  LinkStats links_;
  bool finished_ = false;
  fusion::RobotUpload upload_;  ///< its map; the keyframes went to the transport
  std::size_t keyframes_uploaded_ = 0, keyframe_bytes_uploaded_ = 0;
  std::uint64_t stream_seq_ = 0;  ///< next entry of the robot's log
  fusion::RobotMap streamed_;     ///< the map as the server has it (all graph entries so far)
  std::map<double, std::size_t> streamed_frame_;  ///< frame time → its index in streamed_.frames
  double now_s_ = -1e300;                         ///< the latest frame's time

  // The link worker (played at a speed): requests to send, answers back, requests in flight.
  std::mutex link_mutex_;
  std::condition_variable link_cv_;
  std::deque<std::shared_ptr<LinkRequest>> link_todo_;
  std::vector<std::shared_ptr<LinkRequest>> link_done_;
  std::size_t link_in_flight_ = 0;
  bool link_stop_ = false;
  std::thread link_thread_;
};

/// The key of a cached rendering of `simulate:` (OUT/sim/rendering.key): the scene file's text, the
/// overrides, the frame count and the renderer's version, so a rendering is reused only when the
/// same simulator would render the same images. `renderer_version` < 0: this build's
/// (sim::kRendererVersion).
std::string simulationCacheKey(const SimulateSpec& simulate, int renderer_version = -1);

/// Where a simulated pipeline's rendering lives: `simulate.cache_dir`, else <out_dir>/sim.
std::string simulationDir(const PipelineSpec& spec, const std::string& out_dir);

/// Renders the pipeline's scene into `dir`, or reuses an earlier rendering there of the same
/// scene, overrides and frame count (its rendering.key, written last, marks a complete one).
/// UnavailableError in a build without the simulator.
void renderSimulation(const PipelineSpec& spec, const std::string& dir);

/// The embedded default: every robot of the pipeline as a thread of this process, talking through
/// an InProcessTransport, and a FusionSession: fed the robots' streams while they run
/// (`fusion.mode: live`) or their uploads after (`batch`), then the final fusion and the outputs.
/// Called by runPipeline() for pipelines with a `fusion:` section.
RunSummary runMultiRobot(const Config& cfg, PluginRegistry& registry, const PipelineSpec& spec,
                         const RunOptions& options);

}  // namespace mapfuse
