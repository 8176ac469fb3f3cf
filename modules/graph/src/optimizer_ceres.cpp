#include "mapfuse/graph/optimizer_ceres.hpp"

#include <chrono>
#include <memory>

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include "mapfuse/core/log.hpp"
#include "mapfuse/core/timing.hpp"
#include "mapfuse/graph/optimizer_init.hpp"
#include "optimizer_index.hpp"
#include "pose_graph_error_ceres.hpp"

namespace mapfuse::graph {
namespace {

std::unique_ptr<ceres::LossFunction> makeLoss(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
    case RobustLoss::kSoftL1:
      return std::make_unique<ceres::SoftLOneLoss>(scale);
    case RobustLoss::kArctan:
      return std::make_unique<ceres::ArctanLoss>(scale);
    case RobustLoss::kTukey:
      return std::make_unique<ceres::TukeyLoss>(scale);
  }
  return nullptr;
}

ceres::Solver::Options solverOptions(const CeresOptimizerParams& p) {
  ceres::Solver::Options o;
  switch (p.linear_solver) {
    case LinearSolver::kSparseNormalCholesky:
      o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      break;
    case LinearSolver::kDenseNormalCholesky:
      o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
      break;
    case LinearSolver::kCgnr:
      o.linear_solver_type = ceres::CGNR;
      break;
    case LinearSolver::kIterativeSchur:
      o.linear_solver_type = ceres::ITERATIVE_SCHUR;
      break;
  }
  switch (p.sparse_library) {
    case SparseLibrary::kSuiteSparse:
      o.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
      break;
    case SparseLibrary::kEigenSparse:
      o.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
      break;
    case SparseLibrary::kCxSparse:
      o.sparse_linear_algebra_library_type = ceres::CX_SPARSE;
      break;
  }
  o.trust_region_strategy_type =
      p.trust_region == TrustRegion::kDogleg ? ceres::DOGLEG : ceres::LEVENBERG_MARQUARDT;
  o.num_threads = p.threads;
  o.max_num_iterations = p.max_iterations;
  o.function_tolerance = p.function_tolerance;
  o.gradient_tolerance = p.gradient_tolerance;
  o.parameter_tolerance = p.parameter_tolerance;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  return o;
}

/// Σ ρ(rᵀΩr) over the edges: the objective Ceres minimises with a robust loss (times two).
double robustCost(const PoseGraph& graph, const ceres::LossFunction& loss) {
  double sum = 0.0;
  for (const auto& e : graph.edges()) {
    const Vector6d r =
        edgeResidual(e, graph.node(e.from).T_world_node, graph.node(e.to).T_world_node);
    double rho[3];
    loss.Evaluate(r.dot(e.information * r), rho);
    sum += rho[0];
  }
  return sum;
}

}  // namespace

std::string CeresOptimizerParams::validate() const {
  if (!(robust_scale > 0)) return "robust_scale must be > 0";
  if (threads < 1) return "threads must be >= 1";
  if (max_iterations < 0) return "max_iterations must be >= 0";
  if (!(function_tolerance >= 0) || !(gradient_tolerance >= 0) || !(parameter_tolerance >= 0))
    return "tolerances must be >= 0";
  std::string why;
  if (!solverOptions(*this).IsValid(&why)) return "invalid solver settings: " + why;
  return "";
}

CeresOptimizer::CeresOptimizer(Params p) : p_(p) {}

void CeresOptimizer::doOptimize(PoseGraph& graph, OptimizeResult& r) const {
  std::unique_ptr<ceres::LossFunction> loss = makeLoss(p_.robust, p_.robust_scale);
  // The objective being minimised: chi2, or its robust version.
  auto objective = [&](const PoseGraph& g, double chi2) {
    return loss ? robustCost(g, *loss) : chi2;
  };
  if (loss) r.initial_objective = objective(graph, r.initial.chi2);

  // 1. Initialisation (kept only when it improves on the poses passed in, if asked).
  auto t0 = std::chrono::steady_clock::now();
  PoseGraph start = graph;
  const InitResult init =
      r.warm_start ? InitResult{InitMode::kOdometry, true, ""} : initialisePoses(start, p_.init);
  r.init = init.mode;
  if (init.ok && init.mode != InitMode::kOdometry) {
    const GraphCost c = evaluateCost(start);
    if (!p_.keep_input_if_better ||
        objective(start, c.chi2) <= (loss ? r.initial_objective : r.initial.chi2)) {
      graph = std::move(start);
      r.after_init = c;
    } else {
      r.init = InitMode::kOdometry;
    }
  } else if (!init.ok) {
    r.init = InitMode::kOdometry;
    r.termination = "initialisation failed (" + init.message + "); started from the input poses. ";
  }
  r.init_ms = msSince(t0);

  // 2. Refinement.
  t0 = std::chrono::steady_clock::now();
  const detail::IndexedGraph ig = detail::indexGraph(graph);
  std::vector<double> x(7 * ig.ids.size());
  for (std::size_t k = 0; k < ig.ids.size(); ++k) {
    const Eigen::Isometry3d& T = graph.node(ig.ids[k]).T_world_node;
    Eigen::Map<Eigen::Vector3d> t(&x[7 * k]);
    Eigen::Map<Eigen::Quaterniond> q(&x[7 * k + 3]);
    t = T.translation();
    q = Eigen::Quaterniond(T.linear()).normalized();
  }
  detail::PoseManifold manifold;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  for (std::size_t k = 0; k < ig.ids.size(); ++k) {
    problem.AddParameterBlock(&x[7 * k], 7, &manifold);
    if (ig.anchor[k]) problem.SetParameterBlockConstant(&x[7 * k]);
  }
  for (const auto& e : ig.edges)
    problem.AddResidualBlock(new detail::PoseGraphCost(*e.edge), loss.get(), &x[7 * e.i],
                             &x[7 * e.j]);
  ceres::Solver::Summary summary;
  if (!ig.edges.empty()) ceres::Solve(solverOptions(p_), &problem, &summary);
  r.solve_ms = msSince(t0);
  if (!ig.edges.empty()) {
    logger().debug("ceres optimizer:\n{}", summary.FullReport());
    for (const auto& it : summary.iterations)
      logger().debug("  iteration {:3d}  cost {:.9g}  change {:.3g}  step {:.3g}  linear {:.1f} ms",
                     it.iteration, 2 * it.cost, 2 * it.cost_change, it.step_norm,
                     1e3 * it.step_solver_time_in_seconds);
  }

  r.iterations = summary.iterations.empty() ? 0 : static_cast<int>(summary.iterations.size()) - 1;
  r.converged = summary.termination_type == ceres::CONVERGENCE || ig.edges.empty();
  r.solver_failed = summary.termination_type == ceres::FAILURE;
  r.termination += ig.edges.empty() ? std::string("no edges") : summary.message;
  if (!summary.IsSolutionUsable() && !ig.edges.empty()) {
    r.solver_failed = true;
    return;
  }
  for (std::size_t k = 0; k < ig.ids.size(); ++k) {
    if (ig.anchor[k]) continue;
    const Eigen::Quaterniond q = Eigen::Map<const Eigen::Quaterniond>(&x[7 * k + 3]).normalized();
    graph.node(ig.ids[k]).T_world_node =
        poseFromTranslationQuaternion(Eigen::Map<const Eigen::Vector3d>(&x[7 * k]), q);
  }
  if (loss) r.final_objective = robustCost(graph, *loss);
}

}  // namespace mapfuse::graph
