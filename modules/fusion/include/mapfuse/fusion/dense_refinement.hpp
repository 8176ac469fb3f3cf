#pragma once
// Dense pose refinement after the link-node fusion (beyond the paper; the model is Open3D's
// reconstruction system, "refine registration"): the link-nodes put every robot into one frame
// to a few centimetres, but the map needs the keyframes to agree to millimetres. For every pair of
// keyframes of one group (any robots; only of different robots with within_robot false) that
// overlap at the fused poses, the refiner (e.g. fast_gicp) registers their depth, seeded with
// the fused relative pose; the pairs that converge with enough overlap and a small correction
// become edges of the merged graph (with the refiner's information), the graph is optimized
// again, edges whose residual stays large are dropped and it is optimized once more. With `passes:
// 2` the pairs are chosen and registered again at the refined poses (the previous pass's edges are
// replaced, not kept).
#include <cstddef>
#include <string>
#include <vector>

#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/fusion/fuser.hpp"
#include "mapfuse/fusion/keyframe_images.hpp"
#include "mapfuse/fusion/robot_map.hpp"
#include "mapfuse/graph/optimizer.hpp"
#include "mapfuse/registration/gate.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse::fusion {

struct DenseRefinementParams {
  int passes = 1;                     ///< 0: off
  double max_distance_m = 1.5;        ///< camera centres farther apart are not compared
  double max_angle_deg = 45.0;        ///< optical axes turned more are not compared
  double min_overlap = 0.3;           ///< fraction of depth samples the other view sees too
  double overlap_tolerance_m = 0.05;  ///< a sample is seen by the other view within this depth
  int overlap_step_px = 16;           ///< depth samples for the overlap: every n-th pixel
  int max_pairs_per_keyframe = 8;     ///< the most overlapping pairs first, up to this many each
  int min_index_gap = 2;              ///< same robot: keyframes closer in index are not paired
  /// A pair's registration (registration/gate.hpp): fitness 0.3, no RMSE bound, and the refined
  /// pose moves the fused relative pose (the seed) by at most 10 cm / 3 deg.
  RegistrationGate gate{0, 0.3, std::numeric_limits<double>::infinity(), 0.1, 3.0, false};
  double residual_translation_m = 0.05;  ///< after optimizing, edges with a larger error ...
  double residual_rotation_deg = 2.0;    ///< ... or this are dropped, and it is optimized again
  int threads = 2;  ///< registrations in parallel (results do not depend on it)
  /// Re-weighting rounds of the refinement edges (Cauchy weights on their metric residual, the
  /// other edges untouched); 0: plain least squares.
  int robust_rounds = 0;
  double robust_translation_m = 0.01;  ///< Cauchy scale of the translation residual
  double robust_rotation_deg = 0.3;    ///< Cauchy scale of the rotation residual
  /// Also pair keyframes of one robot (its revisits); false: only keyframes of different robots,
  /// a robot's own pairs being its SLAM's (loop closures, keyframe_graph's dense pass).
  bool within_robot = true;

  /// Flattened into the fuser's params with the prefix `refine_`.
  template <class V>
  void visit(V& v) {
    v.param("refine_passes", passes, "",
            "Dense refinement passes after the fusion when a refiner is set (fusion.refiner); "
            "0: off. Each pass pairs overlapping keyframes, registers them and re-optimizes.");
    v.param("refine_max_distance_m", max_distance_m, "m",
            "Keyframes whose camera centres are farther apart are not paired.");
    v.param("refine_max_angle_deg", max_angle_deg, "deg",
            "Keyframes whose optical axes differ by more are not paired.");
    v.param("refine_min_overlap", min_overlap, "",
            "Pair keyframes when at least this fraction of one's depth samples is seen by the "
            "other at the fused poses (both ways).");
    v.param("refine_overlap_tolerance_m", overlap_tolerance_m, "m",
            "A depth sample is seen by the other view when its depth there agrees within this.");
    v.param("refine_overlap_step_px", overlap_step_px, "px",
            "Depth samples for the overlap test: every n-th pixel in u and v.");
    v.param("refine_max_pairs_per_keyframe", max_pairs_per_keyframe, "",
            "Most overlapping pairs first; a keyframe takes part in at most this many.");
    v.param("refine_min_index_gap", min_index_gap, "",
            "Keyframes of one robot closer than this in index are not paired (odometry has them).");
    v.param("refine_within_robot", within_robot, "",
            "Also pair keyframes of the same robot (its revisits). false: only keyframes of "
            "different robots are paired; a robot's own pairs are left to its SLAM (loop "
            "closures, keyframe_graph's dense pass), whose graph already relates them.");
    v.section("refine_gate", gate,
              "Refinement: a pair's registration, seeded with the fused relative pose "
              "(min_inliers unused)");
    v.deprecated("refine_min_fitness", gate.min_fitness, "refine_gate.min_fitness");
    v.deprecated("refine_max_correction_m", gate.max_correction_m, "refine_gate.max_correction_m");
    v.deprecated("refine_max_correction_deg", gate.max_correction_deg,
                 "refine_gate.max_correction_deg");
    v.param("refine_residual_translation_m", residual_translation_m, "m",
            "After optimizing, drop refinement edges whose error is larger, optimize again ...");
    v.param("refine_residual_rotation_deg", residual_rotation_deg, "deg",
            "... or whose rotation error is larger.");
    v.param("refine_threads", threads, "",
            "Registrations run on this many threads (results do not depend on it).");
    v.param("refine_robust_rounds", robust_rounds, "",
            "Rounds of re-weighting the refinement edges by w = 1 / (1 + u^2), u^2 = (t / "
            "refine_robust_translation_m)^2 + (angle / refine_robust_rotation_deg)^2 of their "
            "residual, each followed by an optimization (a Cauchy loss on these edges only; the "
            "refiner's information is far more confident than its errors). 0: off.");
    v.param("refine_robust_translation_m", robust_translation_m, "m",
            "Cauchy scale of a refinement edge's translation residual.");
    v.param("refine_robust_rotation_deg", robust_rotation_deg, "deg",
            "Cauchy scale of a refinement edge's rotation residual.");
  }
  std::string validate() const;
};

/// Adds refiner edges between overlapping keyframes of each group to `graph` (which holds the
/// fused poses) and re-optimizes it with `optimizer`; `last` gets the last optimization's result.
/// Keyframes without depth are skipped. The robots' keyframes are read, never changed.
RefinementStats refineDense(PoseGraph& graph, const std::vector<RobotGroup>& groups,
                            const std::vector<RobotMap>& robots, const Refiner& refiner,
                            const graph::Optimizer& optimizer, const DenseRefinementParams& p,
                            graph::OptimizeResult& last);
/// The same with the keyframes' images read from `images`, one keyframe at a time (the server
/// keeps them encoded): each keyframe is decoded once to prepare it and once per pass for the
/// overlap tests, and only the refiner's prepared data and a sparse depth sample stay.
RefinementStats refineDense(PoseGraph& graph, const std::vector<RobotGroup>& groups,
                            const KeyframeImages& images, const Refiner& refiner,
                            const graph::Optimizer& optimizer, const DenseRefinementParams& p,
                            graph::OptimizeResult& last);

}  // namespace mapfuse::fusion
