#pragma once
// Pose-graph optimizer stage (DESIGN §3, interface "optimizer"): moves the nodes of a PoseGraph to
// minimise the edges' error. Implementations: `ceres` (SE(3), analytic Jacobians, chordal
// initialisation), `pcl_lum` and `pcl_elch` (PCL's graph tooling, as weaker alternatives).
//
// The public call is non-virtual: it validates the graph, evaluates the costs before and after,
// times the call and decides whether the result is usable; plugins implement doOptimize().
#include <limits>
#include <string>

#include "mapfuse/core/params.hpp"
#include "mapfuse/core/pose_graph.hpp"

namespace mapfuse::graph {

/// Where the optimizer starts from.
enum class InitMode {
  kAuto,          ///< defaultInitFor(graph)
  kOdometry,      ///< the graph's current poses (warm start)
  kChordal,       ///< chordal relaxation of the rotations, then translations (chordal.hpp)
  kSpanningTree,  ///< measurements composed along a breadth-first tree from the fixed node(s)
};
const char* toString(InitMode mode);
const EnumTable<InitMode>& initModeTable();

/// The initialisation `auto` picks: chordal for a merged graph of several robots (one robot's frame
/// is then only known through a few link edges, so its current poses say little) and for any graph
/// with cycles; odometry for a tree (its poses are already consistent with every edge).
InitMode defaultInitFor(const PoseGraph& graph);

/// Costs of a graph at some poses.
struct GraphCost {
  double chi2 = 0.0;     ///< PoseGraph::chi2(): Σ rᵀΩr with r = [t_err; Log R_err]
  double se_sync = 0.0;  ///< SE-Sync objective (se_sync_objective.hpp)
};

/// Result of one optimize() call, as a value with its diagnostics (STYLE §6).
struct OptimizeResult {
  std::string optimizer;  ///< registry name of the plugin
  /// Asked to start from the poses passed in, without an initialisation (a warm start from an
  /// earlier optimum of a grown graph: the incremental fusion). Set by optimize().
  bool warm_start = false;
  InitMode init = InitMode::kOdometry;  ///< initialisation actually used
  GraphCost initial;                    ///< at the poses passed in
  GraphCost after_init;                 ///< after the initialisation
  GraphCost final_cost;                 ///< at the poses returned
  /// The objective the plugin minimises when it is not chi2 (e.g. with a robust loss), at the poses
  /// passed in and at the result; NaN when it is chi2. `usable` compares these when they are set.
  double initial_objective = std::numeric_limits<double>::quiet_NaN();
  double final_objective = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;                ///< solver iterations (outer iterations for PCL's LUM/ELCH)
  double init_ms = 0.0;              ///< time of the initialisation
  double solve_ms = 0.0;             ///< time of the iterative refinement
  double total_ms = 0.0;             ///< whole optimize() call, cost evaluations included
  bool converged = false;            ///< the solver met its tolerances
  bool solver_failed = false;        ///< the solver reported a numerical failure
  bool usable = false;               ///< the poses returned may be used (see reason)
  std::string reason;                ///< why usable is true or false, in words
  std::string termination;           ///< the solver's own termination message
  std::size_t nodes = 0, edges = 0;  ///< graph size
  std::size_t fixed_nodes = 0;       ///< nodes held constant (PoseNode::fixed and gauge anchors)
};

class Optimizer {
 public:
  static constexpr const char* kInterfaceName = "optimizer";
  virtual ~Optimizer() = default;

  /// Optimizes the poses of `graph` in place; edges and ids are untouched. Never throws on a
  /// numerical problem: a non-finite solution restores the input poses and is reported as not
  /// usable. Throws InputError for a graph with edges that refer to missing nodes. With
  /// `warm_start` the graph's poses are the start (the plugin's initialisation is skipped).
  OptimizeResult optimize(PoseGraph& graph, bool warm_start = false) const;

 protected:
  /// Moves the poses and fills the solver's fields of `result`: init, after_init (evaluateCost()
  /// after the initialisation; it starts as a copy of `initial`), iterations, init_ms, solve_ms,
  /// converged, solver_failed, termination, and initial/final_objective when the plugin does not
  /// minimise chi2. optimize() fills the rest.
  virtual void doOptimize(PoseGraph& graph, OptimizeResult& result) const = 0;
  /// Registry name, for the result.
  virtual std::string name() const = 0;
};

/// Both costs of a graph at its current poses.
GraphCost evaluateCost(const PoseGraph& graph);

}  // namespace mapfuse::graph
