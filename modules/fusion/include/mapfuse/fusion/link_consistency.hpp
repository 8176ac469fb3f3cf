#pragma once
// Consistency of link-nodes between two robots (pairwise consistency maximisation, PCM: Mangelson,
// Dominic, Eustice, Vasudevan, ICRA 2018, with metric instead of Mahalanobis thresholds).
//
// A link between robot A's node a and robot B's node b measures Z = T_a_b (B's node camera into
// A's node camera). With the robots' own graphs it implies where B's frame sits in A's frame:
//
//   T_A_B = T_A_a · Z · T_B_b⁻¹        (paper eq. 5 with T_l = T_A_a · Z, T_c = T_B_b, T_i² = I)
//
// Two links (a1, b1, Z1) and (a2, b2, Z2) of the same pair agree when the loop
//
//   E = Z1⁻¹ · T_a1_a2 · Z2 · T_b2_b1      (T_a1_a2 = T_A_a1⁻¹ T_A_a2: A's own odometry)
//
// is the identity; E is the discrepancy of their two T_A_B expressed at node b1, where a lever arm
// cannot inflate the translation error. Odometry drifts with the distance travelled between the
// link nodes, so the translation and rotation thresholds grow with it.
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/pose_graph.hpp"
#include "mapfuse/fusion/link.hpp"

namespace mapfuse::fusion {

/// A link written from robot A (the lower id of the pair) to robot B, whichever robot found it.
struct OrientedLink {
  NodeId node_a;                                            ///< the link's node in robot A
  NodeId node_b;                                            ///< the link's node in robot B
  Eigen::Isometry3d T_a_b = Eigen::Isometry3d::Identity();  ///< B's node camera into A's
  std::size_t source = 0;                                   ///< caller's index of the link
};

/// `link` oriented towards robot `robot_a` (inverts it when robot_a is the observed robot).
OrientedLink orient(const LinkNode& link, int robot_a, std::size_t source);

/// How far two estimates disagree, and the drift-grown thresholds they are judged by.
struct Discrepancy {
  double translation_m = 0.0;
  double rotation_deg = 0.0;
  double travel_m = 0.0;  ///< distance travelled between the compared nodes (odometry drift)
};

struct ConsistencyThresholds {
  double translation_m = 0.15;      ///< at zero travel
  double rotation_deg = 3.0;        ///< at zero travel
  double translation_per_m = 0.05;  ///< added per metre travelled (odometry drift)
  double rotation_deg_per_m = 0.5;  ///< added per metre travelled
  bool accepts(const Discrepancy& d) const;
  double maxTranslation(double travel_m) const {
    return translation_m + translation_per_m * travel_m;
  }
  double maxRotation(double travel_m) const { return rotation_deg + rotation_deg_per_m * travel_m; }
};

/// One robot's graph with the distance travelled up to each node (nodes in index order), so the
/// drift between two nodes can be bounded.
class RobotOdometry {
 public:
  RobotOdometry() = default;
  explicit RobotOdometry(const PoseGraph* graph);
  const Eigen::Isometry3d& pose(const NodeId& id) const { return graph_->node(id).T_world_node; }
  /// Path length along the graph's node order between two of its nodes.
  double travel(const NodeId& a, const NodeId& b) const;
  const PoseGraph& graph() const { return *graph_; }

 private:
  const PoseGraph* graph_ = nullptr;
  std::map<std::int64_t, double> travelled_m_;
};

/// T_A_B implied by one link (see the file comment).
Eigen::Isometry3d impliedRobotTransform(const OrientedLink& l, const RobotOdometry& a,
                                        const RobotOdometry& b);

/// Discrepancy of two links of the same pair (the loop E of the file comment).
Discrepancy pairwiseDiscrepancy(const OrientedLink& l1, const OrientedLink& l2,
                                const RobotOdometry& a, const RobotOdometry& b);

/// Discrepancy between a link and an estimate of T_A_B from elsewhere (another chain of robots):
/// the link's measurement against the one the estimate predicts, Z⁻¹ · T_A_a⁻¹ · T_A_B · T_B_b.
/// `travel_m` is left to the caller (it depends on the chain).
Discrepancy discrepancyToEstimate(const OrientedLink& l, const Eigen::Isometry3d& T_A_B,
                                  const RobotOdometry& a, const RobotOdometry& b);

/// Largest set of mutually consistent items given a symmetric consistency matrix (exact maximum
/// clique, Bron–Kerbosch with pivoting). `members` is the clique with the smallest summed `cost`
/// over its internal pairs (cost[i][j]), sorted. `tied` holds every clique of that size, `members`
/// first and then by cost (at most kMaxTiedCliques of them); `tie` is set when there are several.
/// Beyond `max_steps` recursion steps the search stops and returns the best cliques found so far
/// (`exact` false).
struct CliqueResult {
  std::vector<std::size_t> members;
  std::vector<std::vector<std::size_t>> tied;
  bool tie = false;
  bool exact = true;
};
constexpr std::size_t kMaxTiedCliques = 64;
CliqueResult maximumClique(const std::vector<std::vector<bool>>& consistent,
                           const std::vector<std::vector<double>>& cost,
                           std::size_t max_steps = 200000);

/// Equally large cliques that share a link say the same thing about where the robots met (the
/// shared link is consistent with all of them); cliques with nothing in common are competing
/// hypotheses. Groups the cliques (indices into `cliques`) by shared members, transitively; each
/// group is sorted, the groups by their first clique.
std::vector<std::vector<std::size_t>> cliqueHypotheses(
    const std::vector<std::vector<std::size_t>>& cliques);

}  // namespace mapfuse::fusion
