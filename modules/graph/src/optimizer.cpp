#include "mapfuse/graph/optimizer.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "mapfuse/core/log.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/graph/se_sync_objective.hpp"
#include "optimizer_index.hpp"

namespace mapfuse::graph {
namespace {

bool allPosesFinite(const PoseGraph& graph) {
  for (const auto& kv : graph.nodes())
    if (!kv.second.T_world_node.matrix().allFinite()) return false;
  return true;
}

std::string format(const char* fmt, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), fmt, a, b);
  return buf;
}

/// Decides `usable` and `reason` from the solver's report and the costs (STYLE §6).
void judge(OptimizeResult& r) {
  const bool own = !std::isnan(r.initial_objective) && !std::isnan(r.final_objective);
  const double before = own ? r.initial_objective : r.initial.chi2;
  const double after = own ? r.final_objective : r.final_cost.chi2;
  // Slack for round-off (and float solvers) on a graph that is already at its optimum.
  const double slack = 1e-6 * before + 1e-6 * static_cast<double>(r.edges);
  if (r.solver_failed) {
    r.usable = false;
    r.reason = "solver failed: " + r.termination;
  } else if (after > before + slack) {
    r.usable = false;
    r.reason = format("final cost %.6g is higher than the cost %.6g of the poses passed in", after,
                      before);
  } else if (r.converged) {
    r.usable = true;
    r.reason = format("converged; cost %.6g -> %.6g", before, after);
  } else {
    r.usable = true;
    r.reason = format("stopped before meeting the tolerances, but cost went down %.6g -> %.6g",
                      before, after);
  }
}

}  // namespace

GraphCost evaluateCost(const PoseGraph& graph) {
  return {graph.chi2(), seSyncObjective(graph)};
}

OptimizeResult Optimizer::optimize(PoseGraph& graph, bool warm_start) const {
  const auto t0 = std::chrono::steady_clock::now();
  OptimizeResult r;
  r.warm_start = warm_start;
  r.optimizer = name();
  r.nodes = graph.nodeCount();
  r.edges = graph.edgeCount();
  if (graph.empty()) {
    r.reason = "empty graph: nothing to optimize";
    return r;
  }
  r.fixed_nodes = detail::indexGraph(graph).anchorCount();
  r.initial = evaluateCost(graph);
  r.after_init = r.initial;
  std::vector<std::pair<NodeId, Eigen::Isometry3d>> backup;
  backup.reserve(graph.nodeCount());
  for (const auto& [id, node] : graph.nodes()) backup.emplace_back(id, node.T_world_node);

  doOptimize(graph, r);

  if (!allPosesFinite(graph)) {
    for (const auto& [id, T] : backup) graph.node(id).T_world_node = T;
    r.final_cost = r.initial;
    r.usable = false;
    r.reason =
        "solver produced non-finite poses; the input poses were restored (" + r.termination + ")";
  } else {
    r.final_cost = evaluateCost(graph);
    judge(r);
  }
  r.total_ms = msSince(t0);
  logger().debug("optimizer {}: {} nodes, {} edges, chi2 {:.6g} -> {:.6g}, {} iterations, {}",
                 r.optimizer, r.nodes, r.edges, r.initial.chi2, r.final_cost.chi2, r.iterations,
                 r.reason);
  return r;
}

}  // namespace mapfuse::graph
