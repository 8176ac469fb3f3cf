#pragma once
// Graph builder `keyframe_graph` (issue 3 item 3, paper §III.A): RGBD-SLAM-style keyframe pose
// graph.
//
// Per frame: extract features once, match against the current keyframe's cached features, RANSAC,
// refine on depth (the refiner's information matrix weights the edge). When the frame moved far
// enough from its keyframe (translation, rotation) or overlaps it too little, it becomes the next
// keyframe with an odometry edge from the previous one; a new keyframe is then checked against
// older keyframes for loop closures (loop_closure.hpp), verified with the same keypoint + refiner
// chain. The graph is optimized every M keyframes that brought a loop closure, and at finish().
//
// Failures: a frame that fails against its keyframe is retried against the last tracked frame
// (promoted to a keyframe), then relocalised against the most recent keyframes, then against all
// keyframes ranked by appearance. Each failure is counted with its reason.
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "mapfuse/core/params.hpp"
#include "mapfuse/graph/graph_builder.hpp"
#include "mapfuse/graph/loop_closure.hpp"
#include "mapfuse/registration/gate.hpp"

namespace mapfuse::graph {

/// Where the first frame is placed.
enum class OriginMode {
  kIdentity,     ///< the first frame is the world origin
  kGroundTruth,  ///< the first frame's dataset pose, when it has one (else identity)
};

struct KeyframeGraphParams {
  // --- origin ---
  OriginMode origin = OriginMode::kIdentity;
  // --- odometry acceptance ---
  /// A frame against its keyframe (registration/gate.hpp): 12 RANSAC inliers for the keypoint
  /// guess to be used, refiner fitness 0.35 and RMSE 2 cm, refined vs keypoint guess within
  /// 10 cm / 5 deg (larger jumps are suspect).
  RegistrationGate track_gate{12, 0.35, 0.02, 0.1, 5.0, true};
  bool motion_model =
      true;  ///< also try the constant-velocity guess (no keypoints, or a better fit)
  /// When the keypoints' refinement agreed with them but overlapped too little, a motion-model
  /// estimate farther than this from it is a different answer, and the keypoints' is kept.
  /// Infinite = off (the motion model's estimate is taken whenever it overlaps enough).
  double motion_max_disagreement_m = std::numeric_limits<double>::infinity();
  double motion_max_disagreement_deg = std::numeric_limits<double>::infinity();
  // --- keyframes ---
  double keyframe_translation_m = 0.1;     ///< new keyframe when the frame moved this far ...
  double keyframe_rotation_deg = 10.0;     ///< ... or turned this much from its keyframe ...
  double keyframe_min_overlap = 0.55;      ///< ... or the refiner's fitness fell below this
  double keyframe_min_inlier_ratio = 0.0;  ///< ... or the keypoint inlier ratio fell below this
  // --- loop closures ---
  LoopSearchParams loop;
  /// A verified loop closure: 25 RANSAC inliers, fitness 0.3, RMSE 2 cm, within 10 cm / 5 deg.
  RegistrationGate loop_gate{25, 0.3, 0.02, 0.1, 5.0, true};
  /// Near candidates whose keypoints fail are refined from the current estimate and accepted
  /// with at least this fitness (geometry only, so stricter); 0 = keypoints required.
  double loop_geometric_min_fitness = 0.0;
  double loop_max_residual_m = 0.05;   ///< after optimizing, loop edges with larger errors are
  double loop_max_residual_deg = 3.0;  ///< removed (and the graph re-optimized)
  int final_pass_candidates = 2;       ///< finish(): candidates per keyframe in the last pass
  int bow_words = 256;                 ///< vocabulary size
  int bow_iterations = 3;              ///< k-majority / k-means rounds when learning it
  int seed = 7;                        ///< vocabulary sampling seed
  // --- dense pass (finish) ---
  double dense_radius_m = 0.0;        ///< keyframe pairs this close at the optimized poses ...
  double dense_max_angle_deg = 45.0;  ///< ... and viewing directions this close get an edge
  /// A dense edge (geometry only, from the optimized poses): fitness 0.5, RMSE 2 cm, within
  /// 10 cm / 5 deg of the optimized relative pose.
  RegistrationGate dense_gate{0, 0.5, 0.02, 0.1, 5.0, true};
  // --- optimization ---
  int optimize_every =
      10;  ///< optimize after every M new keyframes (when loops were added); 0 = at finish only
  // --- recovery ---
  int relocalise_recent = 5;      ///< first try the most recent keyframes ...
  int relocalise_candidates = 5;  ///< ... then this many of all keyframes, by appearance and place
  int new_segment_after_lost = 30;  ///< after this many lost frames in a row, start a new keyframe
  double new_segment_information = 1e-2;  ///< weight of the edge that bridges the gap (0 = none)
  // --- memory ---
  /// Keyframes released with a reload (GraphBuilder::releaseImages) keep their refiner frame
  /// only while they are among this many most recently used; the others prepare it again from
  /// the reloaded depth when a registration needs it (0 = every keyframe keeps its own).
  int refiner_frames_kept = 32;

  template <class V>
  void visit(V& v) {
    v.choice("origin", origin,
             {{"identity", OriginMode::kIdentity}, {"ground_truth", OriginMode::kGroundTruth}},
             "Pose of the first frame: identity, or the dataset's ground truth when it has one.");
    v.section("track_gate", track_gate,
              "Tracking (a frame against its keyframe; the keypoint estimate is the guess)");
    v.param("motion_model", motion_model, "",
            "Also refine from the constant-velocity guess (tracks texture-less frames).");
    v.param("motion_max_disagreement_m", motion_max_disagreement_m, "m",
            "When keypoints and their refinement agree but overlap too little, a motion-model "
            "estimate farther than this from theirs is refused and theirs kept (.inf = off) ...");
    v.param("motion_max_disagreement_deg", motion_max_disagreement_deg, "deg",
            "... or turned more than this from theirs.");
    v.param("keyframe_translation_m", keyframe_translation_m, "m",
            "New keyframe when the frame is this far from its keyframe.");
    v.param("keyframe_rotation_deg", keyframe_rotation_deg, "deg",
            "New keyframe when the frame is turned this much from its keyframe.");
    v.param("keyframe_min_overlap", keyframe_min_overlap, "",
            "New keyframe when the refiner fitness against the keyframe falls below this.");
    v.param("keyframe_min_inlier_ratio", keyframe_min_inlier_ratio, "",
            "New keyframe when the keypoint inlier ratio falls below this (0 = off).");
    v.param("loop_radius_m", loop.radius_m, "m",
            "Loop candidates: keyframes whose estimated position is within this radius.");
    v.param("loop_max_angle_deg", loop.max_angle_deg, "deg",
            "Loop candidates: viewing directions at most this far apart.");
    v.param("loop_candidates", loop.max_candidates, "", "At most K candidates per keyframe.");
    v.param("loop_skip_recent", loop.skip_recent, "",
            "The N most recent keyframes are not loop candidates (N >= 1).");
    v.param("loop_min_similarity", loop.min_similarity, "",
            "Near candidates need at least this bag-of-words similarity (0..1).");
    v.param("loop_appearance_candidates", loop.appearance_candidates, "",
            "Extra candidates anywhere in the map, chosen by appearance alone.");
    v.param("loop_min_appearance_similarity", loop.min_appearance_similarity, "",
            "Appearance-only candidates need at least this similarity (0..1).");
    v.section("loop_gate", loop_gate, "Verified loop closure");
    v.param("loop_geometric_min_fitness", loop_geometric_min_fitness, "",
            "Near candidates without keypoint support: refine from the estimate, accept with this "
            "fitness (0 = keypoints required).");
    v.param("loop_max_residual_m", loop_max_residual_m, "m",
            "After optimizing, loop edges with a larger translation error are removed ...");
    v.param("loop_max_residual_deg", loop_max_residual_deg, "deg", "... or rotation error.");
    v.param("final_pass_candidates", final_pass_candidates, "",
            "finish(): loop candidates per keyframe in the final pass (0 = no pass).");
    v.param("dense_radius_m", dense_radius_m, "m",
            "finish(): after the loop-closure pass, every pair of keyframes this close at the "
            "optimized poses gets a refiner edge (geometry only), then the graph is re-optimized "
            "(0 = no dense pass).");
    v.param("dense_max_angle_deg", dense_max_angle_deg, "deg",
            "Dense pass: viewing directions at most this far apart.");
    v.section("dense_gate", dense_gate,
              "Dense pass (the optimized relative pose is the guess; min_inliers unused)");
    // The flat keys of earlier versions. loop_max_rmse_m and loop_max_correction_* were the
    // dense pass's bounds as well.
    v.deprecated("track_min_inliers", track_gate.min_inliers, "track_gate.min_inliers");
    v.deprecated("track_min_fitness", track_gate.min_fitness, "track_gate.min_fitness");
    v.deprecated("track_max_rmse_m", track_gate.max_rmse_m, "track_gate.max_rmse_m");
    v.deprecated("track_max_correction_m", track_gate.max_correction_m,
                 "track_gate.max_correction_m");
    v.deprecated("track_max_correction_deg", track_gate.max_correction_deg,
                 "track_gate.max_correction_deg");
    v.deprecated("loop_min_inliers", loop_gate.min_inliers, "loop_gate.min_inliers");
    v.deprecated("loop_min_fitness", loop_gate.min_fitness, "loop_gate.min_fitness");
    for (RegistrationGate* g : {&loop_gate, &dense_gate}) {
      v.deprecated("loop_max_rmse_m", g->max_rmse_m, "loop_gate/dense_gate.max_rmse_m");
      v.deprecated("loop_max_correction_m", g->max_correction_m,
                   "loop_gate/dense_gate.max_correction_m");
      v.deprecated("loop_max_correction_deg", g->max_correction_deg,
                   "loop_gate/dense_gate.max_correction_deg");
    }
    v.deprecated("dense_min_fitness", dense_gate.min_fitness, "dense_gate.min_fitness");
    v.param("bow_words", bow_words, "", "Bag-of-words vocabulary size.");
    v.param("bow_iterations", bow_iterations, "",
            "Clustering rounds when learning the vocabulary.");
    v.param("seed", seed, "", "Seed of the vocabulary sampling.");
    v.param("optimize_every", optimize_every, "keyframes",
            "Optimize after this many new keyframes when loops were added; 0 = at finish only.");
    v.param("relocalise_recent", relocalise_recent, "keyframes",
            "Lost tracking: first try this many of the most recent keyframes ...");
    v.param("relocalise_candidates", relocalise_candidates, "keyframes",
            "... then this many of all keyframes, ranked by appearance and place.");
    v.param(
        "new_segment_after_lost", new_segment_after_lost, "frames",
        "After this many lost frames in a row, start a new keyframe at the last pose (0 = never).");
    v.param("new_segment_information", new_segment_information, "",
            "Information (times identity) of the edge bridging a new segment; 0 = no edge.");
    v.param("refiner_frames_kept", refiner_frames_kept, "keyframes",
            "Keyframes whose images the caller released with a reload keep their prepared "
            "refiner frame while among this many most recently used; the others prepare it again "
            "from the reloaded depth when needed, to the same result (0 = all are kept).");
  }
  std::string validate() const;
};

class KeyframeGraphBuilder final : public GraphBuilder {
 public:
  using Params = KeyframeGraphParams;
  explicit KeyframeGraphBuilder(Params params);
  ~KeyframeGraphBuilder() override;

 protected:
  void doSetStages(std::unique_ptr<KeypointRegistration> keypoints,
                   std::unique_ptr<Refiner> refiner, std::unique_ptr<Optimizer> optimizer) override;
  TrackResult doAddFrame(const Frame& frame) override;
  void doFinish() override;
  const PoseGraph& doGraph() const override { return graph_; }
  const std::vector<Keyframe>& doKeyframes() const override { return keyframes_; }
  const FeatureSet* doKeyframeFeatures(std::int64_t index) const override;
  RefinerFrame doKeyframeRefinerFrame(std::int64_t index) override;
  std::size_t doReleaseImages(std::int64_t index, DepthReload reload) override;
  Trajectory doTrajectory() const override;
  SlamStats doStats() const override { return stats_; }

 private:
  struct Cached;        // a frame's features and refiner data
  struct Candidate;     // a tracked frame that may become a keyframe
  struct Odometry;      // one registration attempt's outcome
  struct Registration;  // one registration against a keyframe, while it is made
  struct TrackedPose {
    double timestamp_s = 0.0;
    std::int64_t keyframe = 0;
    Eigen::Isometry3d T_keyframe_camera = Eigen::Isometry3d::Identity();
  };

  /// The frame being registered: its features, and its refiner frame when a refinement needs it.
  struct Source {
    const FeatureSet& features;
    std::function<RefinerFrame()> refiner;
  };
  Source sourceOf(const Cached& frame) const;
  Source sourceOf(std::int64_t keyframe);
  Odometry registerAgainst(std::int64_t keyframe, const Source& frame,
                           const std::optional<Eigen::Isometry3d>& motion_guess, bool is_loop,
                           PhaseTimes& times);
  /// Keyframe `keyframe`'s refiner frame: cached, or prepared again from its reloaded depth.
  RefinerFrame refinerFrame(std::int64_t keyframe);
  /// Marks a reloadable keyframe's refiner frame as just used; drops the least recently used
  /// ones beyond refiner_frames_kept.
  void touchRefinerFrame(std::int64_t keyframe);
  std::int64_t addKeyframe(const Frame& frame, Cached cached, const Eigen::Isometry3d& T_world,
                           std::optional<std::int64_t> from, const Eigen::Isometry3d& T_from_to,
                           const Matrix6d& information, EdgeKind kind);
  TrackResult processFrame(const Frame& frame);
  TrackResult track(const Frame& frame, Cached cached);
  TrackResult relocalise(const Frame& frame, Cached cached, const std::string& why);
  /// The keyframes relocalise() tries, in order: recent ones (false: with the motion model),
  /// then candidates by place and appearance (true: loop-closure thresholds).
  std::vector<std::pair<std::int64_t, bool>> relocaliseOrder(const Cached& cached) const;
  TrackResult newSegment(const Frame& frame, Cached cached);
  void searchLoops(std::int64_t keyframe, int max_candidates);
  void densePass();
  void maybeOptimize();
  void optimize();
  bool pruneLoopEdges();
  void recordFrontEnd();
  /// Constant-velocity guess of the next frame, relative to `keyframe`.
  std::optional<Eigen::Isometry3d> motionGuess(std::int64_t keyframe) const;
  Eigen::Isometry3d worldPose(std::int64_t keyframe) const;
  NodeId node(std::int64_t keyframe) const { return NodeId{robotId(), keyframe}; }
  void countReason(const std::string& reason) { ++stats_.reasons[reason]; }

  Params p_;
  std::unique_ptr<KeypointRegistration> keypoints_;
  std::unique_ptr<Refiner> refiner_;
  std::unique_ptr<Optimizer> optimizer_;

  PoseGraph graph_;
  std::vector<Keyframe> keyframes_;
  std::vector<std::unique_ptr<Cached>> cache_;  ///< per keyframe
  /// Per keyframe: how to read its depth again, once released with a reload (else empty).
  std::vector<DepthReload> reload_;
  /// Reloadable keyframes whose refiner frame is cached, most recently used first.
  std::deque<std::int64_t> kept_refiner_frames_;
  AppearanceIndex appearance_;
  std::set<std::pair<std::int64_t, std::int64_t>> tried_pairs_;  ///< loop pairs verified already
  std::vector<TrackedPose> trajectory_;
  SlamStats stats_;

  std::set<std::pair<std::int64_t, std::int64_t>> loop_edges_;   ///< (from, to) prunable
  std::set<std::pair<std::int64_t, std::int64_t>> dense_edges_;  ///< of those, the dense pass's
  PhaseTimes frame_times_;    ///< front-end times of the current frame
  double optimize_ms_ = 0.0;  ///< optimizer time within the current frame

  std::int64_t reference_ = -1;                ///< keyframe the next frame is tracked against
  std::unique_ptr<Candidate> last_;            ///< last tracked frame, when it is not a keyframe
  std::optional<TrackedPose> last_pose_;       ///< pose of the last tracked frame
  std::optional<Eigen::Isometry3d> velocity_;  ///< T_previous_last of the last two tracked frames
  std::optional<std::int64_t> last_sequence_;
  double last_timestamp_s_ = 0.0;
  int lost_in_a_row_ = 0;
  int keyframes_since_optimize_ = 0;
  bool loops_since_optimize_ = false;
  bool finished_ = false;
};

}  // namespace mapfuse::graph
