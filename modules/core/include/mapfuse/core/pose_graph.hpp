#pragma once
// Pose graph with (robot, index) node ids, so graphs of several robots never collide (DESIGN §4).
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "mapfuse/core/se3.hpp"

namespace mapfuse {

struct NodeId {
  int robot = 1;
  std::int64_t index = 0;

  friend bool operator==(const NodeId& a, const NodeId& b) {
    return a.robot == b.robot && a.index == b.index;
  }
  friend bool operator!=(const NodeId& a, const NodeId& b) { return !(a == b); }
  friend bool operator<(const NodeId& a, const NodeId& b) {
    return a.robot != b.robot ? a.robot < b.robot : a.index < b.index;
  }
  std::string str() const;  ///< "r1:42"
};

enum class EdgeKind {
  kOdometry,     ///< consecutive keyframes of one robot
  kLoopClosure,  ///< non-consecutive keyframes of one robot
  kLink,         ///< between two robots (a link-node, paper §III.C)
  kPrior,        ///< anything else read from a file
};
const char* toString(EdgeKind kind);

struct PoseNode {
  NodeId id;
  Eigen::Isometry3d T_world_node = Eigen::Isometry3d::Identity();  ///< node-to-world
  double timestamp_s = 0.0;
  bool fixed = false;  ///< held constant by optimizers (gauge)
};

/// Relative measurement: T_from_to maps points from `to` into `from`;
/// ideally T_world_from^-1 · T_world_to. Information in tangent order (translation, rotation).
struct PoseEdge {
  NodeId from;
  NodeId to;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();
  Matrix6d information = Matrix6d::Identity();
  EdgeKind kind = EdgeKind::kOdometry;
};

class PoseGraph {
 public:
  /// Adds or replaces a node. Throws InputError on a non-finite or non-orthonormal pose.
  void addNode(const PoseNode& node);
  /// Adds an edge; both nodes must exist (InputError otherwise).
  void addEdge(const PoseEdge& edge);

  bool hasNode(const NodeId& id) const { return nodes_.count(id) != 0; }
  const PoseNode& node(const NodeId& id) const;  ///< throws InputError if absent
  PoseNode& node(const NodeId& id);
  const std::map<NodeId, PoseNode>& nodes() const { return nodes_; }
  const std::vector<PoseEdge>& edges() const { return edges_; }
  std::vector<PoseEdge>& mutableEdges() { return edges_; }
  std::size_t nodeCount() const { return nodes_.size(); }
  std::size_t edgeCount() const { return edges_.size(); }
  bool empty() const { return nodes_.empty(); }

  /// Robots that have at least one node, ascending.
  std::vector<int> robots() const;
  /// Connected components (by edges), each a sorted list of node ids; largest first.
  std::vector<std::vector<NodeId>> connectedComponents() const;

  /// Sum over edges of r^T Ω r with r = [t_err; Log(R_err)] of T_from_to^-1 · T_from^-1 · T_to.
  double chi2() const;

  /// Applies T_new_old to every node of `robot` (all robots when robot < 0).
  void transformNodes(const Eigen::Isometry3d& T_new_old, int robot = -1);

  /// Merges another graph in. Nodes with the same id are replaced by `other`'s.
  void merge(const PoseGraph& other);

 private:
  std::map<NodeId, PoseNode> nodes_;
  std::vector<PoseEdge> edges_;
};

/// Residual of one edge at the given poses, tangent order (translation, rotation).
Vector6d edgeResidual(const PoseEdge& e, const Eigen::Isometry3d& T_world_from,
                      const Eigen::Isometry3d& T_world_to);

}  // namespace mapfuse

template <>
struct std::hash<mapfuse::NodeId> {
  std::size_t operator()(const mapfuse::NodeId& id) const noexcept {
    return std::hash<std::int64_t>()(id.index * 1315423911LL + id.robot);
  }
};
