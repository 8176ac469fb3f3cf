// Google Benchmark: cost and Jacobian evaluation of one pose-graph edge, analytic vs Ceres
// autodiff, and the chordal initialisation and SE-Sync objective on a synthetic graph.
#include <random>

#include <benchmark/benchmark.h>
#include <ceres/autodiff_cost_function.h>

#include "../test/graph_fixtures.hpp"
#include "mapfuse/graph/chordal.hpp"
#include "mapfuse/graph/pose_graph_error.hpp"
#include "mapfuse/graph/se_sync_objective.hpp"
#include "pose_graph_error_ceres.hpp"

namespace mapfuse::graph {
namespace {

/// The same residual, generic, for autodiff (as in the Jacobian test).
struct AutoDiffResidual {
  explicit AutoDiffResidual(const PoseEdge& e)
      : q_ij_inv(Eigen::Quaterniond(e.T_from_to.linear()).conjugate()),
        t_ij(e.T_from_to.translation()),
        S(sqrtInformation(e.information)) {}
  template <class T>
  bool operator()(const T* pi, const T* pj, T* out) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    using Quat = Eigen::Quaternion<T>;
    const Eigen::Map<const Vec3> ti(pi), tj(pj);
    const Quat qi = Eigen::Map<const Quat>(pi + 3).normalized();
    const Quat qj = Eigen::Map<const Quat>(pj + 3).normalized();
    const Quat qij_inv = q_ij_inv.cast<T>();
    const Vec3 rt = qij_inv * (qi.conjugate() * (tj - ti) - t_ij.cast<T>());
    Quat qe = qij_inv * (qi.conjugate() * qj);
    if (qe.w() < T(0)) qe.coeffs() = -qe.coeffs();
    const T n = qe.vec().norm();
    const Vec3 re = (T(2) * atan2(n, qe.w()) / n) * qe.vec();
    Eigen::Matrix<T, 6, 1> r;
    r << rt, re;
    {
      Eigen::Map<Eigen::Matrix<T, 6, 1>> m_(out);
      m_ = S.cast<T>() * r;
    }
    return true;
  }
  Eigen::Quaterniond q_ij_inv;
  Eigen::Vector3d t_ij;
  Matrix6d S;
};

struct EdgeSetup {
  EdgeSetup() {
    std::mt19937 rng(1);
    edge.T_from_to = test::randomPose(rng, 1.0, 0.5);
    edge.information = Matrix6d::Identity() * 100;
    const Eigen::Isometry3d Ti = test::randomPose(rng, 2, 1);
    const Eigen::Isometry3d Tj = Ti * edge.T_from_to * test::randomPose(rng, 0.1, 0.1);
    {
      Eigen::Map<Eigen::Vector3d> m_(xi);
      m_ = Ti.translation();
    }
    {
      Eigen::Map<Eigen::Quaterniond> m_(xi + 3);
      m_ = Eigen::Quaterniond(Ti.linear());
    }
    {
      Eigen::Map<Eigen::Vector3d> m_(xj);
      m_ = Tj.translation();
    }
    {
      Eigen::Map<Eigen::Quaterniond> m_(xj + 3);
      m_ = Eigen::Quaterniond(Tj.linear());
    }
  }
  PoseEdge edge;
  double xi[7], xj[7];
};

void evaluate(benchmark::State& state, const ceres::CostFunction& cost, bool jacobians) {
  EdgeSetup s;
  const double* params[2] = {s.xi, s.xj};
  double r[6], J[2][42];
  double* jac[2] = {J[0], J[1]};
  for (auto _ : state) {
    cost.Evaluate(params, r, jacobians ? jac : nullptr);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(J);
  }
}

void BM_AnalyticResidual(benchmark::State& state) {
  evaluate(state, detail::PoseGraphCost(EdgeSetup().edge), false);
}
void BM_AnalyticResidualAndJacobians(benchmark::State& state) {
  evaluate(state, detail::PoseGraphCost(EdgeSetup().edge), true);
}
void BM_AutoDiffResidualAndJacobians(benchmark::State& state) {
  ceres::AutoDiffCostFunction<AutoDiffResidual, 6, 7, 7> cost(
      new AutoDiffResidual(EdgeSetup().edge));
  evaluate(state, cost, true);
}
BENCHMARK(BM_AnalyticResidual);
BENCHMARK(BM_AnalyticResidualAndJacobians);
BENCHMARK(BM_AutoDiffResidualAndJacobians);

void BM_ChordalInit(benchmark::State& state) {
  const test::SyntheticGraph s = test::makeSpiral(static_cast<int>(state.range(0)), 50, 0.01, 0.01);
  for (auto _ : state) {
    PoseGraph g = s.graph;
    benchmark::DoNotOptimize(initialiseChordal(g).ok);
  }
  state.SetLabel(std::to_string(s.graph.nodeCount()) + " nodes");
}
BENCHMARK(BM_ChordalInit)->Arg(10)->Arg(50)->Unit(benchmark::kMillisecond);

void BM_SeSyncObjective(benchmark::State& state) {
  const test::SyntheticGraph s = test::makeSpiral(50, 50, 0.01, 0.01);
  for (auto _ : state) benchmark::DoNotOptimize(seSyncObjective(s.graph));
}
BENCHMARK(BM_SeSyncObjective)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mapfuse::graph
