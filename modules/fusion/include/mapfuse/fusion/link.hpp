#pragma once
// A link-node (paper §III.C): robot A, at its keyframe j, registered robot B's keyframe k. In the
// merged graph it is an edge between two robots' nodes; the fuser uses it to express B's graph in
// A's frame (paper eq. 5) and rejects it when it disagrees with the other links.
#include <string>

#include <Eigen/Geometry>

#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/core/se3.hpp"

namespace mapfuse::fusion {

struct LinkNode {
  NodeId observer;  ///< A's node j (the robot that found the link)
  NodeId observed;  ///< B's node k
  /// Maps points from B's keyframe camera into A's keyframe camera (T_j_k).
  Eigen::Isometry3d T_observer_observed = Eigen::Isometry3d::Identity();
  Matrix6d information = Matrix6d::Identity();  ///< tangent order (translation, rotation)
  std::string cue;           ///< what triggered it: "detection", "appearance", "injected"
  double timestamp_s = 0.0;  ///< A's time when it was found
  std::size_t inliers = 0;   ///< keypoint inliers of the verifying registration
  double rmse_m = 0.0;       ///< refiner inlier RMSE

  /// The link as a pose-graph edge (kind kLink).
  PoseEdge edge() const {
    PoseEdge e;
    e.from = observer;
    e.to = observed;
    e.T_from_to = T_observer_observed;
    e.information = information;
    e.kind = EdgeKind::kLink;
    return e;
  }
};

}  // namespace mapfuse::fusion
