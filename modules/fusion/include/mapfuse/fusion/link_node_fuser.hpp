#pragma once
// `link_node` fuser (paper §III.D, eq. 1–5): the server-side fusion of the robots' pose graphs.
//
//   1. order the robots as the paper uploads them: robots with link-nodes first, then the robots
//      holding the corresponding nodes, then the rest;
//   2. reject inconsistent link-nodes: per robot pair the largest mutually consistent set of links
//      (PCM, link_consistency.hpp); then pairs strongest first, each pair that closes a cycle of
//      robots checked against the chain of robots it closes. A pair with equally large sets that
//      share no link (repeated structure) comes last and is decided by the chain through the
//      other robots, else by links found at a detection of the robot, else rejected;
//   3. express every robot's graph in its group's reference robot frame by eq. 5, chained along a
//      spanning tree of the accepted robot pairs;
//   4. merge (accepted links become kLink edges), fix the reference robot's first node, optimize
//      jointly with the injected optimizer; optionally reject links whose optimized residual is
//      still large and optimize once more;
//   5. with a refiner set (setRefiner), refine densely: register overlapping keyframes of each
//      group, add them as edges and optimize again (dense_refinement.hpp, params `refine_*`).
// Incremental (a FusionPrior with the previous result): steps 1–3 are skipped while the links are
// unchanged (the previous decisions and groups stand), and step 4 starts from the previous fused
// poses for every group whose robots and reference are unchanged: a node fused before starts at
// its fused pose, a new node where its robot's own graph puts it relative to the robot's latest
// node fused before. The optimizer then runs without its initialisation (warm start).
// Robots no accepted link connects stay separate groups, each in its own first robot's frame.
#include <string>

#include "mapfuse/core/params.hpp"
#include "mapfuse/fusion/dense_refinement.hpp"
#include "mapfuse/fusion/fuser.hpp"
#include "mapfuse/fusion/link_consistency.hpp"

namespace mapfuse::fusion {

enum class LinkPostCheck {
  kNone,      ///< accept what the consistency checks accepted
  kResidual,  ///< after optimizing, reject links whose residual exceeds the residual thresholds
};

struct LinkNodeFuserParams {
  double consistency_translation_m = 0.15;
  double consistency_rotation_deg = 3.0;
  double consistency_translation_per_m = 0.05;
  double consistency_rotation_deg_per_m = 0.5;
  int min_links_per_pair = 1;
  bool cycle_check = true;
  LinkPostCheck post_check = LinkPostCheck::kResidual;
  double residual_translation_m = 0.2;
  double residual_rotation_deg = 5.0;
  int post_check_rounds = 3;
  bool fix_reference_first_node = true;
  DenseRefinementParams refine;  ///< used only when a refiner is set

  template <class V>
  void visit(V& v) {
    v.param("consistency_translation_m", consistency_translation_m, "m",
            "Two links of one robot pair agree when the loop they close through both robots' "
            "odometry misses by at most this (plus the drift allowance below).");
    v.param("consistency_rotation_deg", consistency_rotation_deg, "deg",
            "Rotation the loop of two links may miss by (plus the drift allowance below).");
    v.param("consistency_translation_per_m", consistency_translation_per_m, "m/m",
            "Translation allowance added per metre the robots travelled between the link nodes "
            "(odometry drift).");
    v.param("consistency_rotation_deg_per_m", consistency_rotation_deg_per_m, "deg/m",
            "Rotation allowance added per metre travelled between the link nodes.");
    v.param("min_links_per_pair", min_links_per_pair, "",
            "Robot pairs with fewer mutually consistent links are not merged (1: one link-node "
            "merges two robots, as in the paper; it is reported as unverified).");
    v.param("cycle_check", cycle_check, "",
            "Check a robot pair that closes a cycle of robots against the chain it closes, and "
            "reject it when they disagree (same thresholds, drift along the chain).");
    v.choice("post_check", post_check,
             {{"none", LinkPostCheck::kNone}, {"residual", LinkPostCheck::kResidual}},
             "After the joint optimization: none, or residual (reject links whose error is still "
             "above the residual thresholds, then optimize once more).");
    v.param("residual_translation_m", residual_translation_m, "m",
            "post_check residual: largest translation error of an accepted link after optimizing.");
    v.param("residual_rotation_deg", residual_rotation_deg, "deg",
            "post_check residual: largest rotation error of an accepted link after optimizing.");
    v.param("post_check_rounds", post_check_rounds, "",
            "post_check residual: at most this many rounds of (reject the worst link per group, "
            "optimize again).");
    v.param("fix_reference_first_node", fix_reference_first_node, "",
            "Hold each group's reference robot's first node fixed (the gauge); otherwise the "
            "optimizer picks its own anchor.");
    refine.visit(v);
  }
  std::string validate() const;
  ConsistencyThresholds thresholds() const {
    return {consistency_translation_m, consistency_rotation_deg, consistency_translation_per_m,
            consistency_rotation_deg_per_m};
  }
};

class LinkNodeFuser final : public Fuser {
 public:
  using Params = LinkNodeFuserParams;
  explicit LinkNodeFuser(Params p);

 protected:
  FusionResult doFuse(const std::vector<RobotMap>& robots, graph::Optimizer& optimizer,
                      const FusionPrior& prior, const KeyframeImages* images) override;

 private:
  Params p_;
};

/// Paper §III.D upload order: robots that hold link-nodes (ascending id), then robots they
/// observed (in the order their links name them), then the rest (ascending id).
std::vector<int> paperUploadOrder(const std::vector<RobotMap>& robots);

}  // namespace mapfuse::fusion
