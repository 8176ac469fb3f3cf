#include "optimizer_index.hpp"

#include <algorithm>
#include <numeric>

namespace mapfuse::graph::detail {

std::size_t IndexedGraph::anchorCount() const {
  return static_cast<std::size_t>(std::count(anchor.begin(), anchor.end(), true));
}

IndexedGraph indexGraph(const PoseGraph& graph) {
  IndexedGraph ig;
  ig.ids.reserve(graph.nodeCount());
  ig.index.reserve(graph.nodeCount());
  for (const auto& [id, node] : graph.nodes()) {
    ig.index[id] = static_cast<int>(ig.ids.size());
    ig.ids.push_back(id);
    ig.anchor.push_back(node.fixed);
  }
  ig.edges.reserve(graph.edgeCount());
  for (const auto& e : graph.edges()) {
    const int i = ig.index.at(e.from), j = ig.index.at(e.to);
    if (i != j) ig.edges.push_back({i, j, &e});
  }
  // Union-find for the components; nodes are visited in id order so "first" is the smallest id.
  std::vector<int> parent(ig.ids.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& e : ig.edges) parent[find(e.i)] = find(e.j);
  std::vector<bool> has_anchor(ig.ids.size(), false);
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    if (ig.anchor[k]) has_anchor[find(static_cast<int>(k))] = true;
  for (std::size_t k = 0; k < ig.ids.size(); ++k) {
    const int root = find(static_cast<int>(k));
    if (!has_anchor[root]) {
      ig.anchor[k] = true;
      has_anchor[root] = true;
    }
  }
  return ig;
}

std::vector<Eigen::Isometry3d> posesOf(const PoseGraph& graph, const IndexedGraph& ig) {
  std::vector<Eigen::Isometry3d> T;
  T.reserve(ig.ids.size());
  for (const auto& id : ig.ids) T.push_back(graph.node(id).T_world_node);
  return T;
}

void setPoses(PoseGraph& graph, const IndexedGraph& ig, const std::vector<Eigen::Isometry3d>& T) {
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    if (!ig.anchor[k]) graph.node(ig.ids[k]).T_world_node = T[k];
}

}  // namespace mapfuse::graph::detail
