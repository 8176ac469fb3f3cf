#include "mapfuse/graph/builtins.hpp"

#include "mapfuse/graph/keyframe_graph.hpp"
#include "mapfuse/graph/optimizer_ceres.hpp"
#include "mapfuse/graph/optimizer_pcl.hpp"

namespace mapfuse::graph {

void registerBuiltins(PluginRegistry& registry) {
  auto& optimizers = registry.of<Optimizer>();
  optimizers.add<CeresOptimizer>(
      "ceres",
      "SE(3) pose graph with Ceres: analytic Jacobians, chordal initialisation, robust loss");
  optimizers.add<PclLumOptimizer>(
      "pcl_lum", "PCL's LUM (Lu-Milios) on synthetic correspondences per edge; small graphs only");
  optimizers.add<PclElchOptimizer>(
      "pcl_elch", "PCL's ELCH: distributes each loop closure's error along the graph; heuristic");
  registry.of<GraphBuilder>().add<KeyframeGraphBuilder>(
      "keyframe_graph",
      "Keyframe pose graph: frame-to-keyframe odometry, loop closures, relocalisation");
}

}  // namespace mapfuse::graph
