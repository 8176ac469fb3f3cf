#pragma once
// Graph builder stage (DESIGN §1.4, interface "graph_builder"): turns one robot's RGB-D frames into
// its pose graph (paper §III.A, as RGBD-SLAM does). The registration strategies are injected
// (PCL's setTransformationEstimation pattern), so every stage stays swappable in YAML:
//
//   builder->setStages(keypoints, refiner, optimizer);   // required before the first frame
//   builder->setRobotId(1);
//   for (each frame) TrackResult r = builder->addFrame(frame);
//   builder->finish();                                    // last loop-closure pass + optimization
//   graph(), keyframes(), trajectory(), stats()
//
// The public calls are non-virtual (checks, timing) and forward to protected virtual ones.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/frame.hpp"
#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/core/trajectory.hpp"
#include "mapfuse/graph/optimizer.hpp"
#include "mapfuse/registration/keypoint_registration.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse {

/// What happened to one frame.
struct TrackResult {
  enum class Status {
    kTracked,      ///< registered against the current keyframe
    kNewKeyframe,  ///< registered, and kept as a new keyframe (node)
    kLost,         ///< could not be registered against any keyframe; no pose
    kRelocalised,  ///< odometry failed, but the frame registered against an older keyframe
    kSkipped,      ///< not usable by itself (no depth, repeated frame, ...); no pose
  };
  Status status = Status::kSkipped;
  std::string reason;  ///< why lost / skipped / relocalised ("too few features", "no depth", ...)
  /// Current estimate, camera-to-world (valid unless kSkipped / kLost).
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  /// Set when this frame became a keyframe: its node index.
  std::optional<std::int64_t> keyframe_index;
  /// The keyframe this frame's pose is expressed against (valid unless kSkipped / kLost).
  std::optional<std::int64_t> reference_keyframe;

  bool hasPose() const { return status != Status::kLost && status != Status::kSkipped; }
};
/// "tracked", "new_keyframe", "lost", "relocalised", "skipped".
const char* toString(TrackResult::Status status);

/// Counters and per-stage times of one robot's run, for report.json.
struct SlamStats {
  std::size_t frames = 0;     ///< addFrame() calls
  std::size_t tracked = 0;    ///< frames with a pose (tracked, new keyframe or relocalised)
  std::size_t keyframes = 0;  ///< nodes of the graph
  std::size_t loop_closures_proposed = 0;  ///< candidates that went to geometric verification
  std::size_t loop_closures_accepted = 0;  ///< loop edges in the graph (verified, kept)
  std::size_t loop_closures_removed =
      0;  ///< verified, then removed as inconsistent after optimizing
  /// Edges of keyframe_graph's dense pass in finish() (keyframes that overlap at the optimized
  /// poses, refined from those poses: not loop closures, so counted apart from them).
  std::size_t dense_edges_proposed = 0;  ///< pairs that went to the refiner
  std::size_t dense_edges_accepted = 0;  ///< dense edges in the graph (kept)
  std::size_t dense_edges_removed = 0;   ///< added, then removed as inconsistent after optimizing
  std::size_t tracking_failures = 0;     ///< frames whose odometry against the keyframe failed
  std::size_t relocalisations = 0;       ///< of those, frames recovered against older keyframes
  std::size_t lost = 0;                  ///< frames left without a pose (status kLost)
  std::size_t skipped = 0;               ///< frames not usable by themselves (status kSkipped)
  std::size_t optimizations = 0;         ///< optimizer runs
  /// Keyframes released with a reload (GraphBuilder::releaseImages): refiner frames the builder
  /// dropped from its cache, and those it prepared again when a registration needed them (the
  /// time: times["refiner_reload"], reload and preparation).
  std::size_t refiner_frames_dropped = 0;
  std::size_t refiner_frames_reloaded = 0;
  /// Frames lost or skipped, and tracking failures, by reason ("no depth": 3, ...).
  std::map<std::string, std::size_t> reasons;
  /// Milliseconds. Per frame: features, matching, ransac, refine (incl. the refiner's
  /// preprocessing), frontend (their sum), graph (the rest of addFrame but the optimizer:
  /// keyframes, loop closures, relocalisation), frame (whole addFrame call). Per run of a step:
  /// loop_closure (one keyframe's search and verification), relocalise, optimize.
  StageTimes times;
};

class GraphBuilder {
 public:
  static constexpr const char* kInterfaceName = "graph_builder";
  virtual ~GraphBuilder() = default;

  /// The registration strategies; all three are required (ConfigError otherwise), before the
  /// first frame (calling it later is a ConfigError too).
  void setStages(std::unique_ptr<KeypointRegistration> keypoints, std::unique_ptr<Refiner> refiner,
                 std::unique_ptr<graph::Optimizer> optimizer);
  /// Robot id of the graph's nodes (default 1). Before the first frame.
  void setRobotId(int robot_id);
  int robotId() const { return robot_id_; }

  /// Tracks one frame. Per-frame failures are statuses, never exceptions; throws ConfigError when
  /// setStages() was not called, InputError for invalid intrinsics.
  TrackResult addFrame(const Frame& frame);
  /// Final loop-closure pass over the keyframes and a last optimization. Idempotent.
  void finish();

  /// Nodes (robot, keyframe index) with their current (optimized) poses, odometry and loop edges.
  const PoseGraph& graph() const { return doGraph(); }
  /// The frames kept (colour + depth); keyframes()[i].index == i is node i.
  const std::vector<Keyframe>& keyframes() const { return doKeyframes(); }
  /// Every frame that got a pose, camera-to-world, expressed relative to its keyframe so it
  /// follows the optimized keyframe poses.
  Trajectory trajectory() const { return doTrajectory(); }
  SlamStats stats() const { return doStats(); }

  /// What the builder computed for keyframe `index` with its own stages, for a caller that
  /// registers against the keyframe with the same stages (the link exchange): its features
  /// (nullptr when the builder keeps none, or no such keyframe; valid for the builder's life)
  /// and its prepared refiner frame (one that is not usable, status kInvalidInput, when the
  /// builder keeps none). The refiner frame holds its data itself: it stays usable when the
  /// builder drops its own (below), which it may do for keyframes released with a reload.
  const FeatureSet* keyframeFeatures(std::int64_t index) const { return doKeyframeFeatures(index); }
  RefinerFrame keyframeRefinerFrame(std::int64_t index) { return doKeyframeRefinerFrame(index); }

  /// Reads a released keyframe's depth again (e.g. decoded from what the caller encoded). It
  /// must give the depth the builder was given, to the bit.
  using DepthReload = std::function<DepthImage()>;

  /// Drops keyframe `index`'s images (colour and depth; the rest of keyframes()[index].frame
  /// stays), for a caller that took what it needs of them when the keyframe was made (a robot
  /// encodes each new keyframe for its peers and the server at once). Tracking, loop closures and
  /// the dense pass against it keep working where the builder registers against its cached
  /// features and refiner frame, never the images. With `reload` the builder may also drop the
  /// refiner frame (keyframe_graph keeps the most recently used few) and prepare it again from
  /// the reloaded depth when a registration needs it: the same frame, so the same results.
  /// Returns the bytes of images freed; 0 when the builder keeps no such cache (then the images
  /// stay) or they were released already.
  std::size_t releaseImages(std::int64_t index, DepthReload reload = {}) {
    return doReleaseImages(index, std::move(reload));
  }

 protected:
  virtual void doSetStages(std::unique_ptr<KeypointRegistration> keypoints,
                           std::unique_ptr<Refiner> refiner,
                           std::unique_ptr<graph::Optimizer> optimizer) = 0;
  virtual TrackResult doAddFrame(const Frame& frame) = 0;
  virtual void doFinish() = 0;
  virtual const PoseGraph& doGraph() const = 0;
  virtual const std::vector<Keyframe>& doKeyframes() const = 0;
  virtual Trajectory doTrajectory() const = 0;
  virtual SlamStats doStats() const = 0;
  virtual const FeatureSet* doKeyframeFeatures(std::int64_t) const { return nullptr; }
  virtual RefinerFrame doKeyframeRefinerFrame(std::int64_t) { return {}; }
  virtual std::size_t doReleaseImages(std::int64_t, DepthReload) { return 0; }

 private:
  int robot_id_ = 1;
  bool stages_set_ = false;
  bool started_ = false;
};

}  // namespace mapfuse
