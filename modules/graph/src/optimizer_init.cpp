#include "mapfuse/graph/optimizer_init.hpp"

#include <deque>

#include "mapfuse/graph/chordal.hpp"
#include "optimizer_index.hpp"

namespace mapfuse::graph {

const char* toString(InitMode mode) {
  switch (mode) {
    case InitMode::kAuto:
      return "auto";
    case InitMode::kOdometry:
      return "odometry";
    case InitMode::kChordal:
      return "chordal";
    case InitMode::kSpanningTree:
      return "spanning_tree";
  }
  return "unknown";
}

const EnumTable<InitMode>& initModeTable() {
  static const EnumTable<InitMode> table = {{"auto", InitMode::kAuto},
                                            {"odometry", InitMode::kOdometry},
                                            {"chordal", InitMode::kChordal},
                                            {"spanning_tree", InitMode::kSpanningTree}};
  return table;
}

InitMode defaultInitFor(const PoseGraph& graph) {
  if (graph.robots().size() > 1) return InitMode::kChordal;
  // A forest has edges = nodes − components; any extra edge closes a cycle.
  const std::size_t components = graph.connectedComponents().size();
  return graph.edgeCount() + components > graph.nodeCount() ? InitMode::kChordal
                                                            : InitMode::kOdometry;
}

void initialiseSpanningTree(PoseGraph& graph) {
  const detail::IndexedGraph ig = detail::indexGraph(graph);
  std::vector<Eigen::Isometry3d> T = detail::posesOf(graph, ig);
  // Adjacency: for node k, (edge number, other end).
  std::vector<std::vector<std::pair<int, int>>> adj(ig.ids.size());
  for (std::size_t n = 0; n < ig.edges.size(); ++n) {
    adj[ig.edges[n].i].emplace_back(static_cast<int>(n), ig.edges[n].j);
    adj[ig.edges[n].j].emplace_back(static_cast<int>(n), ig.edges[n].i);
  }
  std::vector<bool> seen(ig.ids.size(), false);
  std::deque<int> queue;
  for (std::size_t k = 0; k < ig.ids.size(); ++k)
    if (ig.anchor[k]) {
      seen[k] = true;
      queue.push_back(static_cast<int>(k));
    }
  while (!queue.empty()) {
    const int k = queue.front();
    queue.pop_front();
    for (const auto& [n, other] : adj[k]) {
      if (seen[other]) continue;
      const auto& e = ig.edges[n];
      // T_j = T_i T_ij, or T_i = T_j T_ij⁻¹ when walking the edge backwards.
      T[other] = e.i == k ? T[k] * e.edge->T_from_to : T[k] * e.edge->T_from_to.inverse();
      T[other] = orthonormalized(T[other]);
      seen[other] = true;
      queue.push_back(other);
    }
  }
  detail::setPoses(graph, ig, T);
}

InitResult initialisePoses(PoseGraph& graph, InitMode mode) {
  InitResult res;
  res.mode = mode == InitMode::kAuto ? defaultInitFor(graph) : mode;
  switch (res.mode) {
    case InitMode::kAuto:
    case InitMode::kOdometry:
      break;
    case InitMode::kSpanningTree:
      initialiseSpanningTree(graph);
      break;
    case InitMode::kChordal: {
      const ChordalResult c = initialiseChordal(graph);
      res.ok = c.ok;
      res.message = c.message;
      break;
    }
  }
  return res;
}

}  // namespace mapfuse::graph
