#pragma once
// Dense indexing of a PoseGraph for the solvers: node i <-> NodeId, edges by index, and the gauge.
// Private to the graph module.
#include <unordered_map>
#include <vector>

#include "mapfuse/core/pose_graph.hpp"

namespace mapfuse::graph::detail {

struct IndexedEdge {
  int i = 0;  ///< index of edge->from
  int j = 0;  ///< index of edge->to
  const PoseEdge* edge = nullptr;
};

struct IndexedGraph {
  std::vector<NodeId> ids;                ///< index -> id, in the graph's (sorted) order
  std::unordered_map<NodeId, int> index;  ///< id -> index
  std::vector<IndexedEdge> edges;         ///< self-loops are left out
  /// Nodes held constant: PoseNode::fixed, and the first node of every connected component that
  /// has no fixed node (the gauge: a pose graph only determines poses up to one rigid motion).
  std::vector<bool> anchor;
  std::size_t anchorCount() const;
};

IndexedGraph indexGraph(const PoseGraph& graph);

/// Poses by index.
std::vector<Eigen::Isometry3d> posesOf(const PoseGraph& graph, const IndexedGraph& ig);
/// Writes poses back (non-anchor nodes only).
void setPoses(PoseGraph& graph, const IndexedGraph& ig, const std::vector<Eigen::Isometry3d>& T);

}  // namespace mapfuse::graph::detail
