#pragma once
// `ceres` optimizer: SE(3) pose graph with Ceres Solver. One 7-vector block per node (t, q) on
// ℝ³ × EigenQuaternionManifold, the analytic error of pose_graph_error.hpp, an optional robust
// loss, fixed nodes held constant, sparse normal Cholesky (SuiteSparse CHOLMOD) by default.
// Starts from the initialisation `init` (chordal for multi-robot graphs and graphs with loops).
#include "mapfuse/graph/optimizer.hpp"

namespace mapfuse::graph {

enum class RobustLoss { kNone, kHuber, kCauchy, kSoftL1, kArctan, kTukey };
enum class LinearSolver { kSparseNormalCholesky, kDenseNormalCholesky, kCgnr, kIterativeSchur };
enum class SparseLibrary { kSuiteSparse, kEigenSparse, kCxSparse };
enum class TrustRegion { kLevenbergMarquardt, kDogleg };

struct CeresOptimizerParams {
  InitMode init = InitMode::kAuto;
  RobustLoss robust = RobustLoss::kNone;
  double robust_scale = 3.0;
  LinearSolver linear_solver = LinearSolver::kSparseNormalCholesky;
  SparseLibrary sparse_library = SparseLibrary::kSuiteSparse;
  TrustRegion trust_region = TrustRegion::kLevenbergMarquardt;
  int threads = 1;
  int max_iterations = 100;
  double function_tolerance = 1e-4;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  bool keep_input_if_better = true;

  template <class V>
  void visit(V& v) {
    v.choice("init", init, initModeTable(),
             "Start poses: auto (chordal for several robots or a graph with loops, odometry for a "
             "tree), odometry (the graph's poses), chordal, spanning_tree.");
    v.choice("robust", robust,
             {{"none", RobustLoss::kNone},
              {"huber", RobustLoss::kHuber},
              {"cauchy", RobustLoss::kCauchy},
              {"soft_l1", RobustLoss::kSoftL1},
              {"arctan", RobustLoss::kArctan},
              {"tukey", RobustLoss::kTukey}},
             "Robust loss on each edge's whitened error.");
    v.param("robust_scale", robust_scale, "",
            "Scale of the robust loss, in units of the whitened error norm (sqrt of chi2).");
    v.choice("linear_solver", linear_solver,
             {{"sparse_normal_cholesky", LinearSolver::kSparseNormalCholesky},
              {"dense_normal_cholesky", LinearSolver::kDenseNormalCholesky},
              {"cgnr", LinearSolver::kCgnr},
              {"iterative_schur", LinearSolver::kIterativeSchur}},
             "Linear solver of each trust-region step.");
    v.choice("sparse_library", sparse_library,
             {{"suite_sparse", SparseLibrary::kSuiteSparse},
              {"eigen_sparse", SparseLibrary::kEigenSparse},
              {"cx_sparse", SparseLibrary::kCxSparse}},
             "Sparse Cholesky library for sparse_normal_cholesky.");
    v.choice("trust_region", trust_region,
             {{"levenberg_marquardt", TrustRegion::kLevenbergMarquardt},
              {"dogleg", TrustRegion::kDogleg}},
             "Trust-region strategy.");
    v.param("threads", threads, "", "Threads for Jacobian evaluation and linear algebra.");
    v.param("max_iterations", max_iterations, "", "Maximum trust-region iterations.");
    v.param("function_tolerance", function_tolerance, "",
            "Stop when the relative cost decrease of a step is below this (1e-4: from a chordal "
            "start the last digits of chi2 are statistically meaningless and cost one sparse "
            "factorisation each).");
    v.param("gradient_tolerance", gradient_tolerance, "",
            "Stop when the max-norm of the projected gradient is below this.");
    v.param("parameter_tolerance", parameter_tolerance, "",
            "Stop when the relative step size is below this.");
    v.param("keep_input_if_better", keep_input_if_better, "",
            "When the initialisation has a higher chi2 than the poses passed in, start from the "
            "poses passed in (a warm start from an earlier optimum is not thrown away).");
  }
  std::string validate() const;
};

class CeresOptimizer final : public Optimizer {
 public:
  using Params = CeresOptimizerParams;
  explicit CeresOptimizer(Params p);

 protected:
  void doOptimize(PoseGraph& graph, OptimizeResult& result) const override;
  std::string name() const override { return "ceres"; }

 private:
  Params p_;
};

}  // namespace mapfuse::graph
