#pragma once
// Fuser stage (DESIGN §1.8, interface "fuser"): on the server, turns the robots' graphs and
// link-nodes into one graph in a common frame (paper eq. 1–5), rejects inconsistent links and
// optimizes jointly. The optimizer is injected (YAML `fusion.optimizer`), as for the graph builder:
//
//   fuser->setOptimizer(std::move(optimizer));
//   fuser->setRefiner(std::move(refiner));          // optional: dense refinement
//   FusionResult r = fuser->fuse(robot_maps);      // robot_maps in any order
//
// Robots no accepted link connects stay separate groups, each in its own first robot's frame.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/fusion/keyframe_images.hpp"
#include "mapfuse/fusion/link.hpp"
#include "mapfuse/fusion/robot_map.hpp"
#include "mapfuse/graph/optimizer.hpp"
#include "mapfuse/registration/refiner.hpp"

namespace mapfuse::fusion {

/// What became of one proposed link-node.
struct LinkDecision {
  LinkNode link;
  bool accepted = false;
  std::string reason;  ///< "consistent", "inconsistent with 3 of 4 links (0.42 m, 12.3 deg)", ...
};

/// Robots merged into one map: the first is the reference whose frame the group uses.
struct RobotGroup {
  std::vector<int> robots;  ///< reference robot first, then in the order they were attached
  /// Per robot: its own frame into the reference robot's frame (T_ref_robot), after optimization.
  std::map<int, Eigen::Isometry3d> T_reference_robot;
};

/// What the refinement did (report.json `fusion.refinement`).
struct RefinementStats {
  int passes = 0;                    ///< passes run
  std::size_t keyframes = 0;         ///< keyframes with depth the refiner prepared
  std::size_t candidates = 0;        ///< pairs with enough overlap (last pass)
  std::size_t tried = 0;             ///< pairs registered, all passes
  std::size_t accepted = 0;          ///< edges kept after the residual check, last pass
  std::size_t not_converged = 0;     ///< refiner status not ok, all passes
  std::size_t low_fitness = 0;       ///< below min_fitness, all passes
  std::size_t large_correction = 0;  ///< moved the seed too far, all passes
  std::size_t large_residual = 0;    ///< dropped after optimizing, all passes
  double prepare_ms = 0.0, pairs_ms = 0.0, register_ms = 0.0, optimize_ms = 0.0;
};

struct FusionResult {
  PoseGraph graph;                  ///< all robots, optimized; each group in its reference frame
  std::vector<RobotGroup> groups;   ///< largest first; a robot that met no one is a group alone
  std::vector<LinkDecision> links;  ///< every proposed link with its decision
  /// Robot order used to attach graphs (paper §III.D: robots with link-nodes first).
  std::vector<int> order;
  graph::OptimizeResult optimizer;  ///< the joint optimization (the last one)
  RefinementStats refinement;       ///< dense refinement (passes 0 when off)
  StageTimes times;                 ///< ms: "merge", "reject", "optimize", "refine", "total"
  bool regrouped = true;      ///< the links were decided and the robots grouped (eq. 1–5) anew
  bool warm_started = false;  ///< the optimization started from the previous fusion's poses

  const RobotGroup* groupOf(int robot) const;
  bool merged(int a, int b) const;  ///< a and b are in one group
};

/// An earlier fusion of the same robots to start from: the incremental fusion of a live run
/// (FusionSession). Without one the fusion starts from scratch (the batch fusion).
struct FusionPrior {
  const FusionResult* previous = nullptr;
  /// The link-nodes changed since `previous` (or a robot joined): the links are decided and the
  /// robots grouped again. Otherwise `previous`'s decisions and groups stand and only the joint
  /// optimization runs.
  bool links_changed = true;
};

class Fuser {
 public:
  static constexpr const char* kInterfaceName = "fuser";
  virtual ~Fuser() = default;

  /// Required before fuse() (ConfigError otherwise).
  void setOptimizer(std::unique_ptr<graph::Optimizer> optimizer);
  /// Optional: registers overlapping keyframes after the fusion (dense refinement, fuser params
  /// `refine_*`); without one the fused poses come from the link-nodes and the robots' graphs.
  void setRefiner(std::unique_ptr<Refiner> refiner);
  /// Checks inputs (distinct robot ids, links between existing nodes; InputError otherwise),
  /// times the call, forwards to doFuse(). With `prior.previous` the fusion is incremental: the
  /// joint optimization starts from the previous fused poses (warm start) wherever the groups
  /// are the same, and the links are decided again only when `prior.links_changed`. The dense
  /// refinement reads the keyframes' images from `images` when given (the server keeps them
  /// encoded, the robots' maps have none), else from the robots' keyframes.
  FusionResult fuse(const std::vector<RobotMap>& robots, const FusionPrior& prior = {},
                    const KeyframeImages* images = nullptr);

 protected:
  virtual FusionResult doFuse(const std::vector<RobotMap>& robots, graph::Optimizer& optimizer,
                              const FusionPrior& prior, const KeyframeImages* images) = 0;
  const Refiner* refiner() const { return refiner_.get(); }  ///< null when none was set

 private:
  std::unique_ptr<graph::Optimizer> optimizer_;
  std::unique_ptr<Refiner> refiner_;
};

}  // namespace mapfuse::fusion
