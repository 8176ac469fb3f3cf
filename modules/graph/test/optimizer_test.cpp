// Every registered optimizer: an exact graph stays put, a drifted graph's error goes down.
// Then the ceres plugin's own options.
#include <gtest/gtest.h>

#include "graph_fixtures.hpp"
#include "mapfuse/graph/builtins.hpp"
#include "mapfuse/graph/optimizer_ceres.hpp"
#include "mapfuse/graph/se_sync_objective.hpp"

namespace mapfuse::graph {
namespace {

std::unique_ptr<Optimizer> make(const std::string& type, const std::string& yaml = "{}") {
  PluginRegistry registry;
  registerBuiltins(registry);
  const Config cfg =
      Config::fromString("optimizer: {type: " + type + ", params: " + yaml + "}", "<test>");
  const YAML::Node node = cfg.root()["optimizer"];
  return registry.of<Optimizer>().create(cfg, StageSpec{type, node["params"], node});
}

class EveryOptimizer : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryOptimizer, LeavesAnExactGraphUnchanged) {
  test::SyntheticGraph s = test::makeSpiral(2, 12);
  const OptimizeResult r = make(GetParam())->optimize(s.graph);
  EXPECT_TRUE(r.usable) << r.reason;
  EXPECT_EQ(r.optimizer, GetParam());
  // pcl_lum works in float.
  const double tol = GetParam() == "pcl_lum" ? 1e-4 : 1e-9;
  EXPECT_LT(test::maxTranslationError(s.graph, s.truth), tol);
  EXPECT_LT(test::maxRotationError(s.graph, s.truth), tol);
}

TEST_P(EveryOptimizer, ReducesTheErrorOfADriftedGraph) {
  test::SyntheticGraph s = test::makeSpiral(3, 12, 0.005, 0.002, 21);
  test::driftPoses(s.graph, 0.05, 0.02);
  const GraphCost before = evaluateCost(s.graph);
  const double pose_error_before = test::maxTranslationError(s.graph, s.truth);
  const OptimizeResult r = make(GetParam())->optimize(s.graph);
  EXPECT_TRUE(r.usable) << r.reason << " / " << r.termination;
  EXPECT_NEAR(r.initial.chi2, before.chi2, 1e-9 * before.chi2);
  EXPECT_LT(r.final_cost.chi2, 0.5 * before.chi2);
  EXPECT_LT(r.final_cost.se_sync, 0.5 * before.se_sync);
  EXPECT_LT(test::maxTranslationError(s.graph, s.truth), pose_error_before);
  EXPECT_TRUE(s.graph.node({1, 0}).T_world_node.isApprox(s.truth[0], 1e-12));  // gauge
  EXPECT_GE(r.iterations, 1);
  EXPECT_GE(r.total_ms, r.init_ms + r.solve_ms - 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Graph, EveryOptimizer, ::testing::Values("ceres", "pcl_lum", "pcl_elch"));

TEST(PclLumOptimizer, FromTheOdometryStartItLowersTheErrorUntilItsStepStopsHelping) {
  // LUM on its own, without an initialisation: its Euler-angle linearisation is only good near the
  // solution, so on drifted spirals it ends at 0.50-0.70 of the starting chi2 (seeds 1-12, both
  // compilers) and stops; the default start (`init: auto`, chordal here) gets it to the optimum.
  for (int seed = 1; seed <= 6; ++seed) {
    test::SyntheticGraph s = test::makeSpiral(3, 12, 0.005, 0.002, seed);
    test::driftPoses(s.graph, 0.05, 0.02);
    const double before = evaluateCost(s.graph).chi2;
    const OptimizeResult r = make("pcl_lum", "{init: odometry}")->optimize(s.graph);
    EXPECT_TRUE(r.usable) << seed << ": " << r.reason;
    EXPECT_EQ(r.init, InitMode::kOdometry);
    EXPECT_LT(r.final_cost.chi2, 0.8 * before) << seed;
    EXPECT_GE(r.iterations, 1) << seed;
  }
}

TEST(CeresOptimizer, EveryInitialisationReachesTheSameOptimum) {
  test::SyntheticGraph s = test::makeSpiral(3, 16, 0.01, 0.005, 8);
  test::driftPoses(s.graph, 0.03, 0.01);
  std::vector<double> finals;
  for (const char* init : {"odometry", "chordal", "spanning_tree"}) {
    PoseGraph g = s.graph;
    const OptimizeResult r =
        make("ceres", std::string("{function_tolerance: 1e-12, init: ") + init + "}")->optimize(g);
    EXPECT_TRUE(r.converged) << init << ": " << r.termination;
    EXPECT_EQ(toString(r.init), std::string(init));
    finals.push_back(r.final_cost.chi2);
  }
  EXPECT_NEAR(finals[0], finals[1], 1e-6 * finals[0]);
  EXPECT_NEAR(finals[0], finals[2], 1e-6 * finals[0]);
}

TEST(CeresOptimizer, ChordalStartIsCloseAndAutoPicksIt) {
  test::SyntheticGraph s = test::makeSpiral(3, 16, 0.01, 0.005, 8);
  test::jitterPoses(s.graph, 2.0, 1.0);  // odometry start is hopeless
  const OptimizeResult r = make("ceres")->optimize(s.graph);
  EXPECT_EQ(r.init, InitMode::kChordal);
  EXPECT_LT(r.after_init.chi2, 0.01 * r.initial.chi2);
  EXPECT_LE(r.final_cost.chi2, r.after_init.chi2);
  EXPECT_TRUE(r.usable) << r.reason;
  EXPECT_LT(test::maxRotationError(s.graph, s.truth), 0.05);
}

TEST(CeresOptimizer, KeepsAWarmStartThatIsBetterThanTheInitialisation) {
  test::SyntheticGraph s = test::makeSpiral(3, 16, 0.01, 0.005, 8);
  ASSERT_TRUE(make("ceres")->optimize(s.graph).usable);
  const OptimizeResult again = make("ceres", "{init: chordal}")->optimize(s.graph);
  EXPECT_EQ(again.init, InitMode::kOdometry);
  EXPECT_NEAR(again.final_cost.chi2, again.initial.chi2, 1e-6 * again.initial.chi2);
}

TEST(CeresOptimizer, HoldsFixedNodes) {
  test::SyntheticGraph s = test::makeSpiral(2, 12, 0.01, 0.005, 3);
  test::driftPoses(s.graph, 0.05, 0.02);
  s.graph.node({1, 7}).fixed = true;
  const Eigen::Isometry3d T7 = s.graph.node({1, 7}).T_world_node;
  const Eigen::Isometry3d T0 = s.graph.node({1, 0}).T_world_node;
  const OptimizeResult r = make("ceres", "{init: odometry}")->optimize(s.graph);
  EXPECT_EQ(r.fixed_nodes, 1u);
  EXPECT_TRUE(s.graph.node({1, 7}).T_world_node.isApprox(T7, 1e-12));
  EXPECT_FALSE(s.graph.node({1, 0}).T_world_node.isApprox(T0, 1e-6));  // no longer the gauge
}

TEST(CeresOptimizer, RobustLossDownweightsAnOutlierLoopClosure) {
  test::SyntheticGraph s = test::makeSpiral(3, 16, 0.005, 0.002, 5);
  PoseEdge bad = s.graph.edges().back();
  bad.from = {1, 3};
  bad.to = {1, 40};
  bad.kind = EdgeKind::kLoopClosure;  // a wrong loop closure: the measurement of another pair
  s.graph.addEdge(bad);
  PoseGraph plain = s.graph, robust = s.graph;
  make("ceres", "{robust: none}")->optimize(plain);
  const OptimizeResult r = make("ceres", "{robust: cauchy, robust_scale: 1.0}")->optimize(robust);
  EXPECT_TRUE(r.usable) << r.reason;
  EXPECT_LT(test::maxTranslationError(robust, s.truth),
            0.2 * test::maxTranslationError(plain, s.truth));
}

TEST(CeresOptimizer, RejectsBadParamsWithTheValidNames) {
  EXPECT_THROW(make("ceres", "{robust: welsch}"), ConfigError);
  EXPECT_THROW(make("ceres", "{threads: 0}"), ConfigError);
  EXPECT_THROW(make("ceres", "{max_iteration: 3}"), ConfigError);
  try {
    make("ceres", "{init: best}");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("spanning_tree"), std::string::npos) << e.what();
  }
}

TEST(CeresOptimizer, PinsDefaults) {
  const CeresOptimizerParams p;
  EXPECT_EQ(p.init, InitMode::kAuto);
  EXPECT_EQ(p.robust, RobustLoss::kNone);
  EXPECT_EQ(p.threads, 1);
  EXPECT_EQ(p.linear_solver, LinearSolver::kSparseNormalCholesky);
  EXPECT_EQ(p.sparse_library, SparseLibrary::kSuiteSparse);
  EXPECT_EQ(p.max_iterations, 100);
  EXPECT_EQ(p.validate(), "");
}

TEST(Optimizer, EmptyGraphIsNotUsableAndDoesNotThrow) {
  PoseGraph g;
  const OptimizeResult r = make("ceres")->optimize(g);
  EXPECT_FALSE(r.usable);
  EXPECT_NE(r.reason.find("empty"), std::string::npos);
}

TEST(PclLum, RefusesGraphsAboveMaxNodes) {
  test::SyntheticGraph s = test::makeSpiral(2, 12);
  const OptimizeResult r = make("pcl_lum", "{max_nodes: 10}")->optimize(s.graph);
  EXPECT_FALSE(r.usable);
  EXPECT_NE(r.reason.find("max_nodes"), std::string::npos) << r.reason;
  EXPECT_LT(test::maxTranslationError(s.graph, s.truth), 1e-12);
}

}  // namespace
}  // namespace mapfuse::graph
