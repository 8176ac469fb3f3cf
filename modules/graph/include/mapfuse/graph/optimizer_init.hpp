#pragma once
// Initialisations an optimizer can start from (InitMode in optimizer.hpp).
#include <string>

#include "mapfuse/graph/optimizer.hpp"

namespace mapfuse::graph {

struct InitResult {
  InitMode mode = InitMode::kOdometry;  ///< the mode applied (kAuto resolved)
  bool ok = true;
  std::string message;  ///< why not ok; the graph then keeps its poses
};

/// Composes the edge measurements along a breadth-first spanning tree grown from the fixed nodes
/// (PoseNode::fixed, or the first node of each component without one), visiting edges in the
/// graph's order. Exact on a noise-free graph; on a noisy one the error piles up along the tree.
void initialiseSpanningTree(PoseGraph& graph);

/// Applies `mode` (kAuto → defaultInitFor(graph)). A failed chordal initialisation leaves the poses
/// as they were and says so.
InitResult initialisePoses(PoseGraph& graph, InitMode mode);

}  // namespace mapfuse::graph
